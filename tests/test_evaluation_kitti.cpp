// The KITTI odometry drift metric against the devkit's own evaluate_odometry.cpp,
// written out again here independently (float precision, as the devkit), on the
// official ground truth of sequences 04 and 07 and perturbed copies of them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "pipeline/evaluation/evaluation.h"
#include "pipeline/recording/poses_io.h"
#include "tests/test_support.h"

using namespace lidarloc;
using namespace lidarloc::evaluation;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = M_PI / 180.0;

// ---- the KITTI devkit (evaluate_odometry.cpp), written out again for the test: float
// distances and errors, a general 4x4 inverse, as the devkit's Matrix class does.
struct DevkitError {
  int first_frame, last_frame;
  float r_err, t_err, len;
};
std::vector<Eigen::Matrix4d> readKittiRaw(const fs::path& file) {
  std::vector<Eigen::Matrix4d> poses;
  std::FILE* fp = std::fopen(file.c_str(), "r");
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
  while (std::fscanf(fp, "%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &p(0, 0), &p(0, 1), &p(0, 2), &p(0, 3),
                     &p(1, 0), &p(1, 1), &p(1, 2), &p(1, 3), &p(2, 0), &p(2, 1), &p(2, 2), &p(2, 3)) == 12)
    poses.push_back(p);
  std::fclose(fp);
  // The file's 7 digits leave the rotations orthonormal to ~1e-7 only; make them exact
  // so that rigid and general inverses agree.
  for (Eigen::Matrix4d& m : poses) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    m.topLeftCorner<3, 3>() = svd.matrixU() * svd.matrixV().transpose();
  }
  return poses;
}
std::vector<DevkitError> devkitErrors(const std::vector<Eigen::Matrix4d>& gt, const std::vector<Eigen::Matrix4d>& est,
                                      const std::vector<float>& lengths) {
  std::vector<float> dist = {0};
  for (std::size_t i = 1; i < gt.size(); ++i) {
    const float dx = gt[i - 1](0, 3) - gt[i](0, 3), dy = gt[i - 1](1, 3) - gt[i](1, 3),
                dz = gt[i - 1](2, 3) - gt[i](2, 3);
    dist.push_back(dist[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  std::vector<DevkitError> errors;
  for (int first = 0; first < static_cast<int>(gt.size()); first += 10) {
    for (float len : lengths) {
      int last = -1;
      for (int i = first; i < static_cast<int>(dist.size()); ++i)
        if (dist[i] > dist[first] + len) {
          last = i;
          break;
        }
      if (last == -1) continue;
      const Eigen::Matrix4d delta_gt = gt[first].inverse() * gt[last];
      const Eigen::Matrix4d delta_est = est[first].inverse() * est[last];
      const Eigen::Matrix4d e = delta_est.inverse() * delta_gt;
      // rotationError and translationError: the entries as float first.
      const float a = e(0, 0), b = e(1, 1), c = e(2, 2);
      const float d = 0.5 * (a + b + c - 1.0);
      const float r_err = std::acos(std::max(std::min(d, 1.0f), -1.0f));
      const float tx = e(0, 3), ty = e(1, 3), tz = e(2, 3);
      const float t_err = std::sqrt(tx * tx + ty * ty + tz * tz);
      errors.push_back({first, last, r_err / len, t_err / len, len});
    }
  }
  return errors;
}

// The devkit's saveStats: float sums over all segments, divided by a float count;
// returned as percent and deg/100 m.
std::pair<double, double> devkitStats(const std::vector<DevkitError>& errors) {
  float t_err = 0, r_err = 0;
  for (const DevkitError& e : errors) {
    t_err += e.t_err;
    r_err += e.r_err;
  }
  const float num = static_cast<float>(errors.size());
  return {100.0 * (t_err / num), 100.0 * (r_err / num) / kDeg};
}

std::vector<Pose> posesOf(const std::vector<Eigen::Matrix4d>& matrices) {
  std::vector<Pose> poses;
  for (const Eigen::Matrix4d& m : matrices) {
    Pose p;
    p.matrix() = m;
    poses.push_back(p);
  }
  return poses;
}

}  // namespace

// ---------------------------------------------------------------- KITTI devkit
// An accurate estimate on a short sequence: the devkit's float acos near 1 moves the
// rotation error by far more than 0.1 % from the double-precision value; lidarloc
// must give the devkit's number, not the double one.
TEST(EvaluationKitti, DriftIsInTheDevkitsSinglePrecision) {
  LIDARLOC_REQUIRE_SHARED(data, "kitti-odometry-gt");
  Eigen::Matrix4d d = Eigen::Matrix4d::Identity();
  d.topLeftCorner<3, 3>() = Eigen::AngleAxisd(1e-5, Eigen::Vector3d(0.3, 1, 0.1).normalized()).toRotationMatrix();
  d.topRightCorner<3, 1>() = Eigen::Vector3d(1e-4, -2e-4, 5e-5);
  const std::vector<Eigen::Matrix4d> gt = readKittiRaw(data / "04.txt");
  std::vector<Eigen::Matrix4d> est = {gt[0]};
  for (std::size_t k = 0; k + 1 < gt.size(); ++k) est.push_back(est.back() * gt[k].inverse() * gt[k + 1] * d);
  const std::vector<float> lengths = {100, 200, 300};
  const std::vector<DevkitError> reference = devkitErrors(gt, est, lengths);
  const auto [t_ref, r_ref] = devkitStats(reference);
  const DriftResult drift = computeKittiDrift(posesOf(gt), posesOf(est), DriftOptions{{100, 200, 300}, 10});
  ASSERT_EQ(drift.segments.size(), reference.size());
  EXPECT_NEAR(drift.rotation_deg_per_100m, r_ref, 1e-4 * r_ref);
  EXPECT_NEAR(drift.translation_percent, t_ref, 1e-4 * t_ref);

  // The same segments in double precision differ by more than the 0.1 % asked for.
  double r_double = 0;
  for (const DevkitError& e : reference) {
    const Eigen::Matrix4d err =
        (est[e.first_frame].inverse() * est[e.last_frame]).inverse() * (gt[e.first_frame].inverse() * gt[e.last_frame]);
    const Eigen::AngleAxisd angle(Eigen::Matrix3d(err.topLeftCorner<3, 3>()));
    r_double += angle.angle() / e.len;
  }
  r_double = 100 * r_double / reference.size() / kDeg;
  EXPECT_GT(std::abs(r_ref - r_double), 1e-3 * r_double) << "the perturbation is too large to show float rounding";
}

TEST(EvaluationKitti, DriftMatchesDevkitOnPerturbedSequences) {
  LIDARLOC_REQUIRE_SHARED(data, "kitti-odometry-gt");
  // A constant per-frame error D on every ground-truth motion: est_{k+1} = est_k M_k D.
  Eigen::Matrix4d d = Eigen::Matrix4d::Identity();
  d.topLeftCorner<3, 3>() =
      (Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(0.0005, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  d.topRightCorner<3, 1>() = Eigen::Vector3d(0.01, -0.004, 0.02);
  for (const char* sequence : {"04.txt", "07.txt"}) {
    const std::vector<Eigen::Matrix4d> gt = readKittiRaw(data / sequence);
    ASSERT_GT(gt.size(), 200u);
    std::vector<Eigen::Matrix4d> est = {gt[0]};
    for (std::size_t k = 0; k + 1 < gt.size(); ++k) est.push_back(est.back() * gt[k].inverse() * gt[k + 1] * d);

    const std::vector<float> lengths = {100, 200, 300, 400, 500, 600, 700, 800};
    const std::vector<DevkitError> reference = devkitErrors(gt, est, lengths);
    const DriftResult drift = computeKittiDrift(posesOf(gt), posesOf(est), {});
    ASSERT_EQ(drift.segments.size(), reference.size()) << sequence;
    for (std::size_t i = 0; i < reference.size(); ++i) {
      EXPECT_EQ(static_cast<int>(drift.segments[i].first), reference[i].first_frame);
      EXPECT_EQ(static_cast<int>(drift.segments[i].last), reference[i].last_frame);
    }
    const auto [t_ref, r_ref] = devkitStats(reference);
    EXPECT_NEAR(drift.translation_percent, t_ref, 1e-6 * t_ref) << sequence;
    EXPECT_NEAR(drift.rotation_deg_per_100m, r_ref, 1e-6 * r_ref) << sequence;
    EXPECT_GT(drift.translation_percent, 0.5) << sequence;  // the perturbation is visible
    for (const DriftLength& per : drift.per_length) {
      double t = 0;
      std::size_t count = 0;
      for (const DevkitError& r : reference)
        if (r.len == static_cast<float>(per.length)) {
          t += r.t_err;
          ++count;
        }
      EXPECT_EQ(per.segments, count);
      EXPECT_NEAR(per.translation_percent, 100 * t / count, 1e-5 * per.translation_percent);  // float sums
    }

    // Every one-frame relative error is D^-1 itself: closed form.
    const RpeResult rpe = computeRpe(posesOf(gt), posesOf(est), {1, DeltaUnit::Frames});
    const double d_angle = Eigen::AngleAxisd(Eigen::Matrix3d(d.topLeftCorner<3, 3>())).angle();
    const double d_norm = d.topRightCorner<3, 1>().norm();
    EXPECT_NEAR(rpe.translation.min, d_norm, 1e-6);
    EXPECT_NEAR(rpe.translation.max, d_norm, 1e-6);
    EXPECT_NEAR(rpe.rotation.max, d_angle, 1e-6);
    EXPECT_NEAR(rpe.rotation.min, d_angle, 1e-6);

    // Ground truth in another world frame has no drift at all.
    std::vector<Pose> moved = posesOf(gt);
    for (Pose& p : moved) p = makePose({3, 1, -2}, RollPitchYaw{0.3, 0.1, -1}) * p;
    EXPECT_LT(computeKittiDrift(posesOf(gt), moved, {}).translation_percent, 1e-6);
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
