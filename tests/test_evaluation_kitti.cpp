// The KITTI odometry drift metric against the devkit's definition written in numpy
// (tests/kitti_devkit_oracle.py, its own loader), on files written here whose
// rotations are not exact: a synthetic drive, and the official ground truth of
// sequences 04 and 07 when the shared data is there.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/evaluation/evaluation.h"
#include "tests/test_support.h"
#include "pipeline/geometry/angles.h"

using namespace lidarloc;
using namespace lidarloc::evaluation;
namespace fs = std::filesystem;

namespace {

// A pose file in the KITTI format, written here with its own printf: every matrix's
// 3x4 values as they are, rotations exact or not.
void writeKittiFile(const fs::path& file, const std::vector<Eigen::Matrix4d>& poses) {
  std::FILE* f = std::fopen(file.c_str(), "w");
  ASSERT_NE(f, nullptr) << file;
  for (const Eigen::Matrix4d& p : poses) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) std::fprintf(f, "%.12e%c", p(r, c), r == 2 && c == 3 ? '\n' : ' ');
  }
  std::fclose(f);
}

// The official ground truth read by the test itself (fscanf, no correction).
std::vector<Eigen::Matrix4d> readKittiFile(const fs::path& file) {
  std::vector<Eigen::Matrix4d> poses;
  std::FILE* fp = std::fopen(file.c_str(), "r");
  if (!fp) return poses;
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
  while (std::fscanf(fp, "%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &p(0, 0), &p(0, 1), &p(0, 2), &p(0, 3),
                     &p(1, 0), &p(1, 1), &p(1, 2), &p(1, 3), &p(2, 0), &p(2, 1), &p(2, 2), &p(2, 3)) == 12)
    poses.push_back(p);
  std::fclose(fp);
  return poses;
}

// A 1.3 km drive of 1 m steps with turns and hills, for a run without the shared data.
std::vector<Eigen::Matrix4d> syntheticDrive() {
  std::vector<Eigen::Matrix4d> poses = {Eigen::Matrix4d::Identity()};
  for (int k = 1; k < 1300; ++k) {
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    step.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(0.02 * std::sin(k / 60.0), Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(0.003 * std::cos(k / 45.0), Eigen::Vector3d::UnitY()))
                                     .toRotationMatrix();
    step(0, 3) = 1.0;
    poses.push_back(poses.back() * step);
  }
  return poses;
}

// An estimate that drifts: every ground-truth motion followed by a small error D.
std::vector<Eigen::Matrix4d> drifted(const std::vector<Eigen::Matrix4d>& gt, double angle, double offset) {
  Eigen::Matrix4d d = Eigen::Matrix4d::Identity();
  d.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, Eigen::Vector3d(0.2, 1, 0.4).normalized()).toRotationMatrix();
  d.topRightCorner<3, 1>() = offset * Eigen::Vector3d(1, -0.4, 2).normalized();
  std::vector<Eigen::Matrix4d> est = {gt[0]};
  for (std::size_t k = 0; k + 1 < gt.size(); ++k) est.push_back(est.back() * gt[k].inverse() * gt[k + 1] * d);
  return est;
}

// Rotations no longer exact: each 3x3 entry moved by up to `entry`, as float output and
// long chains leave them. Returns the largest |R^T R - I| (Frobenius).
double unexact(std::vector<Eigen::Matrix4d>& poses, double entry, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-entry, entry);
  double largest = 0;
  for (Eigen::Matrix4d& p : poses) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) p(r, c) += uniform(random);
    const Eigen::Matrix3d rotation = p.topLeftCorner<3, 3>();
    largest = std::max(largest, (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm());
  }
  return largest;
}

struct OracleDrift {
  std::vector<std::array<double, 5>> segments;  // first, last, length, t_err, r_err
  double translation_percent = 0, rotation_deg_per_100m = 0;
};

// tests/kitti_devkit_oracle.py: the devkit's definition in numpy, its own loader.
OracleDrift oracleDrift(const fs::path& gt, const fs::path& est, const std::string& lengths = "") {
  OracleDrift drift;
  const fs::path out = est.string() + ".oracle";
  const std::string command = "/usr/bin/python3 " + std::string(LIDARLOC_TEST_SOURCE_DIR) + "/kitti_devkit_oracle.py " +
                              gt.string() + " " + est.string() + " " + lengths + " >" + out.string();
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::istringstream text(test::readText(out));
  std::string kind;
  while (text >> kind) {
    if (kind == "segment") {
      std::array<double, 5> s{};
      for (double& v : s) text >> v;
      drift.segments.push_back(s);
    } else {
      std::size_t count = 0;
      text >> count >> drift.translation_percent >> drift.rotation_deg_per_100m;
      EXPECT_EQ(count, drift.segments.size());
    }
  }
  return drift;
}

double relativeDifference(double a, double b) { return std::abs(a - b) / std::abs(b); }

// lidarloc's drift of two KITTI files against the oracle's: the same segments, the
// same means within 1e-5 relative. Returns lidarloc's evaluation.
MethodEvaluation expectDevkitDrift(const fs::path& gt_file, const fs::path& est_file, const DriftOptions& options,
                                   const std::string& lengths, const OracleDrift& oracle) {
  EvaluationOptions evaluation;
  evaluation.drift = options;
  const Evaluation e = evaluate({est_file}, gt_file, evaluation);
  EXPECT_EQ(e.methods.size(), 1u);
  const DriftResult& drift = e.methods.at(0).drift;
  EXPECT_EQ(drift.segments.size(), oracle.segments.size()) << lengths;
  for (std::size_t i = 0; i < std::min(drift.segments.size(), oracle.segments.size()); ++i) {
    EXPECT_EQ(static_cast<double>(drift.segments[i].first), oracle.segments[i][0]);
    EXPECT_EQ(static_cast<double>(drift.segments[i].last), oracle.segments[i][1]);
  }
  EXPECT_LT(relativeDifference(drift.translation_percent, oracle.translation_percent), 1e-5)
      << drift.translation_percent << " vs " << oracle.translation_percent;
  EXPECT_LT(relativeDifference(drift.rotation_deg_per_100m, oracle.rotation_deg_per_100m), 1e-5)
      << drift.rotation_deg_per_100m << " vs " << oracle.rotation_deg_per_100m;
  return e.methods.at(0);
}

// The drift of the same files after the rotations are made exact: what the metric gave
// before it read the files' own matrices.
DriftResult rigidDrift(const MethodEvaluation& m, const DriftOptions& options) {
  return computeKittiDrift(matricesOf(m.matched.ground_truth), matricesOf(m.matched.estimate), options);
}

}  // namespace

// ---------------------------------------------------------------- KITTI devkit
// Rotations 1e-5 to 1e-4 from exact in both files: lidarloc's drift is the devkit's,
// computed on the files' own matrices, and visibly not what exact rotations give.
TEST(EvaluationKitti, DriftMatchesDevkitOnFilesWithInexactRotations) {
  const fs::path dir = test::scratchDir();
  std::vector<std::pair<std::string, std::vector<Eigen::Matrix4d>>> sequences = {{"synthetic", syntheticDrive()}};
  const fs::path shared = test::sharedData("kitti-odometry-gt");
  if (!shared.empty())
    for (const char* sequence : {"04", "07"})
      sequences.push_back({sequence, readKittiFile(shared / (std::string(sequence) + ".txt"))});
  else
    std::cerr << "shared data kitti-odometry-gt not present: the synthetic drive only\n";
  unsigned seed = 1;
  for (auto& [name, gt] : sequences) {
    SCOPED_TRACE(name);
    ASSERT_GT(gt.size(), 200u);
    std::vector<Eigen::Matrix4d> est = drifted(gt, 2e-4, 2e-3);
    const double gt_deviation = unexact(gt, 2e-5, seed++), est_deviation = unexact(est, 2e-5, seed++);
    for (double deviation : {gt_deviation, est_deviation}) {
      EXPECT_GT(deviation, 1e-5);
      EXPECT_LE(deviation, 1e-4);
    }
    const fs::path gt_file = dir / (name + "-gt.txt"), est_file = dir / (name + "-est.txt");
    writeKittiFile(gt_file, gt);
    writeKittiFile(est_file, est);
    const OracleDrift oracle = oracleDrift(gt_file, est_file);
    ASSERT_FALSE(oracle.segments.empty());
    const MethodEvaluation m = expectDevkitDrift(gt_file, est_file, {}, "", oracle);
    EXPECT_GT(m.drift.translation_percent, 0.1);  // the drift is visible

    // Made exact, the same files give another rotation error: the metric must not.
    const DriftResult rigid = rigidDrift(m, {});
    EXPECT_GT(relativeDifference(rigid.rotation_deg_per_100m, oracle.rotation_deg_per_100m), 1e-3)
        << "the inexact rotations do not change the drift: the test could not tell";
  }
}

// An accurate estimate on short segments: the devkit's float acos near 1 moves the
// rotation error by far more than 0.1 % from the double-precision value; lidarloc
// gives the devkit's number.
TEST(EvaluationKitti, DriftIsInTheDevkitsSinglePrecision) {
  const fs::path dir = test::scratchDir();
  const std::vector<Eigen::Matrix4d> gt = syntheticDrive();
  const std::vector<Eigen::Matrix4d> est = drifted(gt, 1e-5, 1e-4);
  writeKittiFile(dir / "gt.txt", gt);
  writeKittiFile(dir / "est.txt", est);
  const OracleDrift oracle = oracleDrift(dir / "gt.txt", dir / "est.txt", "100 200 300");
  expectDevkitDrift(dir / "gt.txt", dir / "est.txt", DriftOptions{{100, 200, 300}, 10}, "100 200 300", oracle);

  // The same segments in double precision differ by more than the 0.1 % asked for.
  double r_double = 0;
  for (const auto& s : oracle.segments) {
    const auto a = static_cast<std::size_t>(s[0]), b = static_cast<std::size_t>(s[1]);
    const Eigen::Matrix4d err = (est[a].inverse() * est[b]).inverse() * (gt[a].inverse() * gt[b]);
    r_double += Eigen::AngleAxisd(Eigen::Matrix3d(err.topLeftCorner<3, 3>())).angle() / s[2];
  }
  r_double = 100 * r_double / oracle.segments.size() / kRadiansPerDegree;
  EXPECT_GT(relativeDifference(oracle.rotation_deg_per_100m, r_double), 1e-3)
      << "the perturbation is too large to show float rounding";
}

TEST(EvaluationKitti, RelativeErrorsAndInvariance) {
  LIDARLOC_REQUIRE_SHARED(data, "kitti-odometry-gt");
  // A constant per-frame error D on every ground-truth motion: est_{k+1} = est_k M_k D.
  Eigen::Matrix4d d = Eigen::Matrix4d::Identity();
  d.topLeftCorner<3, 3>() =
      (Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(0.0005, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  d.topRightCorner<3, 1>() = Eigen::Vector3d(0.01, -0.004, 0.02);
  for (const char* sequence : {"04.txt", "07.txt"}) {
    // Rotations exact, so that a rigid pose holds the matrix as it is.
    std::vector<Pose> gt;
    for (const Eigen::Matrix4d& m : readKittiFile(data / sequence)) gt.push_back(rigidPoseOf(m));
    ASSERT_GT(gt.size(), 200u);
    std::vector<Pose> est = {gt[0]};
    for (std::size_t k = 0; k + 1 < gt.size(); ++k) est.push_back(est.back() * gt[k].inverse() * gt[k + 1] * Pose(d));

    // Every one-frame relative error is D^-1 itself: closed form.
    const RpeResult rpe = computeRpe(gt, est, {1, DeltaUnit::Frames});
    const double d_angle = Eigen::AngleAxisd(Eigen::Matrix3d(d.topLeftCorner<3, 3>())).angle();
    const double d_norm = d.topRightCorner<3, 1>().norm();
    EXPECT_NEAR(rpe.translation.min, d_norm, 1e-6);
    EXPECT_NEAR(rpe.translation.max, d_norm, 1e-6);
    EXPECT_NEAR(rpe.rotation.max, d_angle, 1e-6);
    EXPECT_NEAR(rpe.rotation.min, d_angle, 1e-6);

    // Ground truth in another world frame has no drift at all.
    std::vector<Pose> moved = gt;
    for (Pose& p : moved) p = makePose({3, 1, -2}, RollPitchYaw{0.3, 0.1, -1}) * p;
    EXPECT_LT(computeKittiDrift(matricesOf(gt), matricesOf(moved), {}).translation_percent, 1e-6);
  }
}

TEST(EvaluationKitti, KittiFileAgainstKittiFileByIndex) {
  LIDARLOC_REQUIRE_SHARED(data, "kitti-odometry-gt");
  const Evaluation e = evaluate({data / "04.txt"}, data / "04.txt", {});
  ASSERT_EQ(e.methods.size(), 1u);
  EXPECT_EQ(e.methods[0].association.mode, AssociationMode::Index);
  EXPECT_EQ(e.methods[0].drift.per_length.size(), 3u);  // 393.6 m: 100, 200, 300
  EXPECT_LT(e.methods[0].drift.translation_percent, 1e-6);
  EXPECT_LT(e.methods[0].ate.translation.max, 1e-9);
}
