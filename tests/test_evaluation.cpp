// Evaluation: hand-made trajectories with closed-form answers, association, files, the
// thesis' own CARLA results, run folders and `lidarloc eval` (the KITTI drift against
// the devkit: test_evaluation_kitti.cpp).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/common/error.h"
#include "pipeline/evaluation/evaluation.h"
#include "pipeline/evaluation/report.h"
#include "pipeline/geometry/carla.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/thesis_pairs.h"
#include "tests/test_support.h"
#include "pipeline/geometry/angles.h"

using namespace lidarloc;
using namespace lidarloc::evaluation;
namespace fs = std::filesystem;

namespace {

Pose yawPose(double x, double y, double z, double yaw) { return makePose({x, y, z}, RollPitchYaw{0, 0, yaw}); }

// A curved, slightly climbing path: positions are not collinear, so se3/sim3 are determined.
std::vector<Pose> curvedPath(std::size_t n) {
  std::vector<Pose> poses;
  for (std::size_t k = 0; k < n; ++k) {
    const double s = 0.1 * k;
    poses.push_back(makePose({10 * std::sin(s), 6 * (1 - std::cos(s)), 0.05 * k},
                             RollPitchYaw{0.01 * std::sin(3 * s), 0.02 * std::cos(s), s}));
  }
  return poses;
}

void expectPoseNear(const Pose& a, const Pose& b, double tol) {
  EXPECT_LT((a.translation() - b.translation()).norm(), tol);
  EXPECT_LT(rotationAngle(a.linear().transpose() * b.linear()), tol);
}

void writeText(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

// A poses-only CARLA recording (actor_transforms/ + relative_transform.txt) with frame
// ids first_id..first_id+n-1 at 15 Hz; returns its ground-truth sensor poses (right-handed).
std::vector<Pose> makeCarlaRecording(const fs::path& root, std::size_t n, std::int64_t first_id) {
  fs::create_directories(root / "actor_transforms");
  writeCarlaRelativeTransform(root / "relative_transform.txt", CarlaTransform{0, 0, 2.5, 0, 0, 0});
  const Pose mount = makePose({0, 0, 2.5}, RollPitchYaw{});
  std::vector<Pose> sensor;
  const std::vector<Pose> path = curvedPath(n);
  for (std::size_t k = 0; k < n; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.txt", static_cast<long long>(first_id + k));
    const CarlaTransform vehicle = carlaFromPose(path[k]);
    writeCarlaActorTransform(root / "actor_transforms" / name, {10.0 + k / 15.0, vehicle});
    sensor.push_back(poseFromCarla(vehicle) * mount);
  }
  return sensor;
}

Trajectory trajectoryOf(std::vector<Pose> poses, bool with_ids = false, double t0 = 0) {
  Trajectory t;
  t.name = "test";
  t.source = "hand-made";
  t.description = "hand-made";
  t.poses = std::move(poses);
  for (std::size_t i = 0; i < t.poses.size(); ++i) {
    if (with_ids) t.ids.push_back(static_cast<std::int64_t>(i));
    t.timestamps.push_back(t0 + 0.1 * i);
  }
  return t;
}

}  // namespace

// ---------------------------------------------------------------- closed forms
TEST(EvaluationMetrics, Statistics) {
  const Statistics s = statistics({4, 1, 3, 2});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_DOUBLE_EQ(statistics({5, 1, 3}).median, 3);
}

TEST(EvaluationMetrics, PureOffset) {
  const std::vector<Pose> gt = curvedPath(50);
  const Eigen::Vector3d offset(0.3, -0.2, 0.1);
  std::vector<Pose> est = gt;
  for (Pose& p : est) p.translation() += offset;

  const ThesisMetrics thesis = computeThesisMetrics(gt, est);
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_NEAR(thesis.mean_absolute[axis], std::abs(offset[axis]), 1e-12);
    EXPECT_NEAR(thesis.mean_squared[axis], offset[axis] * offset[axis], 1e-12);
  }
  for (int axis = 3; axis < 6; ++axis) EXPECT_NEAR(thesis.mean_absolute[axis], 0, 1e-12);
  EXPECT_NEAR(thesis.errors[7][kAxisY], -0.2, 1e-12);  // estimate - ground truth

  const AteResult none = computeAte(gt, computeAlignment(gt, est, AlignmentMode::None).apply(est));
  EXPECT_NEAR(none.translation.rmse, offset.norm(), 1e-12);
  EXPECT_NEAR(none.translation.max - none.translation.min, 0, 1e-12);
  EXPECT_NEAR(none.rotation.max, 0, 1e-12);
  for (AlignmentMode mode : {AlignmentMode::Origin, AlignmentMode::SE3, AlignmentMode::Sim3}) {
    const Alignment a = computeAlignment(gt, est, mode);
    EXPECT_LT(computeAte(gt, a.apply(est)).translation.max, 1e-9) << alignmentModeName(mode);
    EXPECT_NEAR(a.scale, 1, 1e-9);
  }
  EXPECT_LT(computeRpe(gt, est, {}).translation.max, 1e-12);
  const DriftResult drift = computeKittiDrift(matricesOf(gt), matricesOf(est), DriftOptions{{2, 5}, 10});
  ASSERT_TRUE(drift.available());
  EXPECT_NEAR(drift.translation_percent, 0, 1e-9);
  // The devkit's acos((trace - 1) / 2) resolves no less than ~1e-8 rad.
  EXPECT_LT(drift.rotation_deg_per_100m, 1e-4);
}

TEST(EvaluationMetrics, PureYawDrift) {
  // Ground truth drives straight along x at 0.5 m a frame; the estimate has the right
  // positions but its heading drifts by omega every frame.
  const double v = 0.5, omega = 0.01;
  const std::size_t n = 40;
  std::vector<Pose> gt, est;
  for (std::size_t k = 0; k < n; ++k) {
    gt.push_back(yawPose(v * k, 0, 0, 0));
    est.push_back(yawPose(v * k, 0, 0, omega * k));
  }
  const ThesisMetrics thesis = computeThesisMetrics(gt, est);
  double am = 0, mse = 0;
  for (std::size_t k = 0; k < n; ++k) {
    am += omega * k / n;
    mse += omega * k * omega * k / n;
  }
  EXPECT_NEAR(thesis.mean_absolute[kAxisYaw], am, 1e-12);
  EXPECT_NEAR(thesis.mean_squared[kAxisYaw], mse, 1e-12);
  EXPECT_NEAR(thesis.mean_absolute[kAxisX] + thesis.mean_absolute[kAxisY] + thesis.mean_absolute[kAxisRoll] +
                  thesis.mean_absolute[kAxisPitch],
              0, 1e-12);

  const AteResult ate = computeAte(gt, est);
  EXPECT_NEAR(ate.translation.max, 0, 1e-12);
  EXPECT_NEAR(ate.rotation.max, omega * (n - 1), 1e-12);

  // RPE over one frame: rotation error omega; translation 2 v |sin(k omega / 2)|.
  const RpeResult rpe = computeRpe(gt, est, {1, DeltaUnit::Frames});
  ASSERT_EQ(rpe.first.size(), n - 1);
  for (std::size_t p = 0; p < rpe.first.size(); ++p) {
    EXPECT_NEAR(rpe.rotation_errors[p], omega, 1e-12);
    EXPECT_NEAR(rpe.translation_errors[p], 2 * v * std::abs(std::sin(rpe.first[p] * omega / 2)), 1e-12);
  }
  // Over 2 m of path: 4 frames later.
  const RpeResult rpe_m = computeRpe(gt, est, {2, DeltaUnit::Metres});
  ASSERT_EQ(rpe_m.first.size(), n - 4);
  EXPECT_EQ(rpe_m.last[0], 4u);
  EXPECT_NEAR(rpe_m.rotation.mean, 4 * omega, 1e-12);

  // Drift over 5 m: the devkit's last frame is the first strictly beyond 5 m (b = a + 11),
  // r_err = 11 omega / 5, t_err = 5.5 * 2 |sin(a omega / 2)| / 5; starts a = 0, 10, 20.
  // In the devkit's float precision: acos of a float cosine resolves ~5e-7 rad here.
  const DriftResult drift = computeKittiDrift(matricesOf(gt), matricesOf(est), DriftOptions{{5}, 10});
  ASSERT_EQ(drift.segments.size(), 3u);
  double t_sum = 0;
  for (const DriftSegment& s : drift.segments) {
    EXPECT_EQ(s.last, s.first + 11);
    EXPECT_NEAR(s.rotation_error, 11 * omega / 5, 2e-7);
    const double t_err = 5.5 * 2 * std::abs(std::sin(s.first * omega / 2)) / 5;
    EXPECT_NEAR(s.translation_error, t_err, 1e-6 * t_err + 1e-9);
    t_sum += t_err;
  }
  EXPECT_NEAR(drift.translation_percent, 100 * t_sum / 3, 1e-6 * drift.translation_percent);
  EXPECT_NEAR(drift.rotation_deg_per_100m, 100 * 11 * omega / 5 / kRadiansPerDegree,
              1e-5 * drift.rotation_deg_per_100m);
  ASSERT_EQ(drift.per_length.size(), 1u);
  EXPECT_EQ(drift.per_length[0].segments, 3u);
}

TEST(EvaluationMetrics, ScaleErrorRecoveredBySim3) {
  const std::vector<Pose> gt = curvedPath(60);
  // The estimate: 0.8 times too small, in another world frame.
  const Pose world = makePose({5, -3, 1}, RollPitchYaw{0.1, -0.2, 1.0});
  std::vector<Pose> est;
  for (const Pose& g : gt) {
    Pose p = g;
    p.translation() *= 0.8;
    est.push_back(world * p);
  }
  const Alignment sim3 = computeAlignment(gt, est, AlignmentMode::Sim3);
  EXPECT_NEAR(sim3.scale, 1.25, 1e-9);
  const AteResult ate_sim3 = computeAte(gt, sim3.apply(est));
  EXPECT_LT(ate_sim3.translation.max, 1e-9);
  EXPECT_LT(ate_sim3.rotation.max, 1e-9);
  const AteResult ate_se3 = computeAte(gt, computeAlignment(gt, est, AlignmentMode::SE3).apply(est));
  EXPECT_GT(ate_se3.translation.rmse, 0.1);
  EXPECT_LT(ate_se3.rotation.max, 1e-9);  // rotations are right; only the scale is off
}

TEST(EvaluationMetrics, AngleDifferencesWrapAcross180Degrees) {
  std::vector<Pose> gt, est;
  for (int k = 0; k < 10; ++k) {
    const double gt_yaw = (k % 2 ? -179.5 : 179.0) * kRadiansPerDegree;
    gt.push_back(yawPose(k, 0, 0, gt_yaw));
    est.push_back(yawPose(k, 0, 0, gt_yaw + 2 * kRadiansPerDegree));  // crosses +-180 deg
  }
  const ThesisMetrics thesis = computeThesisMetrics(gt, est);
  EXPECT_NEAR(thesis.mean_absolute[kAxisYaw], 2 * kRadiansPerDegree, 1e-12);
  EXPECT_NEAR(thesis.mean_squared[kAxisYaw], 4 * kRadiansPerDegree * kRadiansPerDegree, 1e-12);
  for (const auto& e : thesis.errors) EXPECT_NEAR(e[kAxisYaw], 2 * kRadiansPerDegree, 1e-12);
  EXPECT_NEAR(computeAte(gt, est).rotation.max, 2 * kRadiansPerDegree, 1e-12);
}

TEST(EvaluationMetrics, AlignmentNeedsSpreadPositions) {
  const std::vector<Pose> gt = curvedPath(10);
  const std::vector<Pose> still(10, yawPose(1, 2, 3, 0));
  EXPECT_THROW(computeAlignment(gt, still, AlignmentMode::SE3), Error);
  EXPECT_THROW(computeAlignment({gt[0], gt[1]}, {gt[0], gt[1]}, AlignmentMode::Sim3), Error);
  EXPECT_THROW(computeRpe(gt, gt, {1.5, DeltaUnit::Frames}), Error);
  EXPECT_FALSE(computeRpe(gt, gt, {50, DeltaUnit::Frames}).available());
  EXPECT_THROW(parseAlignmentMode("umeyama"), Error);
}

// ---------------------------------------------------------------- association
TEST(EvaluationAssociation, ByIdTimeAndIndex) {
  const Trajectory gt = trajectoryOf(curvedPath(20), true);
  Trajectory est = gt;
  est.poses = {gt.poses[3], gt.poses[5], gt.poses[4], gt.poses[9]};
  est.ids = {3, 5, 4, 9};
  est.timestamps = {};
  const Association by_id = associate(est, gt, {});
  EXPECT_EQ(by_id.mode, AssociationMode::FrameId);
  EXPECT_EQ(by_id.ground_truth_index, (std::vector<std::size_t>{3, 4, 5, 9}));
  EXPECT_EQ(by_id.estimate_index, (std::vector<std::size_t>{0, 2, 1, 3}));

  Trajectory timed = trajectoryOf(curvedPath(20), false, 0.004);  // 4 ms late
  const Association by_time = associate(timed, trajectoryOf(curvedPath(20)), {});
  EXPECT_EQ(by_time.mode, AssociationMode::Timestamp);
  EXPECT_EQ(by_time.size(), 20u);
  EXPECT_NEAR(by_time.largest_time_difference, 0.004, 1e-9);

  AssociationOptions strict;
  strict.max_time_difference = 0.001;
  try {
    associate(timed, trajectoryOf(curvedPath(20)), strict);
    FAIL() << "expected too few matches";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("too few poses match: 0 of 20"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--t-max-diff"), std::string::npos) << e.what();
  }

  Trajectory bare = gt;
  bare.ids.clear();
  bare.timestamps.clear();
  EXPECT_EQ(associate(bare, gt, {}).mode, AssociationMode::Index);
  bare.poses.pop_back();
  EXPECT_THROW(associate(bare, gt, {}), Error);
  AssociationOptions by_time_only;
  by_time_only.mode = AssociationMode::Timestamp;
  EXPECT_THROW(associate(bare, gt, by_time_only), Error);
}

// ---------------------------------------------------------------- files
TEST(EvaluationFiles, WrittenTrajectoriesParseBack) {
  const fs::path dir = test::scratchDir();
  const Trajectory t = trajectoryOf(curvedPath(30), false, 1234.5);
  writeTumTrajectory(dir / "t_tum.txt", t);
  writeKittiTrajectory(dir / "t_kitti.txt", t);
  const Trajectory tum = loadTrajectoryFile(dir / "t_tum.txt");
  const Trajectory kitti = loadTrajectoryFile(dir / "t_kitti.txt");
  ASSERT_EQ(tum.size(), 30u);
  ASSERT_EQ(kitti.size(), 30u);
  EXPECT_FALSE(kitti.hasTimestamps());
  for (std::size_t i = 0; i < 30; ++i) {
    EXPECT_NEAR(tum.timestamps[i], t.timestamps[i], 1e-9);
    expectPoseNear(tum.poses[i], t.poses[i], 1e-6);
    expectPoseNear(kitti.poses[i], t.poses[i], 1e-6);
  }
  // Plain TUM as other tools expect: a comment header, then 8 numbers a line.
  std::ifstream in(dir / "t_tum.txt");
  std::string header, line;
  std::getline(in, header);
  std::getline(in, line);
  EXPECT_EQ(header, "# timestamp tx ty tz qx qy qz qw");
  std::istringstream fields(line);
  EXPECT_EQ(std::distance(std::istream_iterator<std::string>(fields), std::istream_iterator<std::string>()), 8);

  Trajectory untimed = t;
  untimed.timestamps.clear();
  EXPECT_THROW(writeTumTrajectory(dir / "x.txt", untimed), Error);
}

TEST(EvaluationFiles, MissingAndEmptyInputsSayWhat) {
  const fs::path dir = test::scratchDir();
  const GroundTruth gt{trajectoryOf(curvedPath(5), true), false, "hand-made", false, {}};
  try {
    loadEstimates(dir / "nope", gt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nope: not found"), std::string::npos) << e.what();
  }
  fs::create_directories(dir / "empty");
  try {
    loadEstimates(dir / "empty", gt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no estimates here"), std::string::npos) << e.what();
  }
  writeText(dir / "bad" / "poses_kitti.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n");
  writeText(dir / "bad" / "frames.csv", "frame_index,frame_id,timestamp\n0,0,0.0\n");
  try {
    loadEstimates(dir / "bad", gt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frames.csv: has 1 frames but poses_kitti.txt has 2 poses"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(loadGroundTruth(dir / "no-recording"), InputError);
}

// ---------------------------------------------------------------- thesis pairs
TEST(EvaluationThesisPairs, ChainReproducesGroundTruthAcrossGaps) {
  const fs::path dir = test::scratchDir();
  const std::vector<Pose> sensor = makeCarlaRecording(dir / "rec", 20, 500);
  const GroundTruth gt = loadGroundTruth(dir / "rec");
  ASSERT_TRUE(gt.native_frame_left_handed);
  ASSERT_EQ(gt.trajectory.size(), 20u);
  // Pairs as the thesis (and `lidarloc run`) write them: T = inv(P_B) P_A in CARLA's
  // left-handed sensor frame; frames 503, 507 and 508 are skipped.
  const std::vector<int> chain = {0, 1, 2, 4, 5, 6, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19};
  fs::create_directories(dir / "pairs");
  const Eigen::Matrix4d s = Eigen::Vector4d(1, -1, 1, 1).asDiagonal();
  for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
    ThesisPairResult pair;
    pair.source_id = 500 + chain[k];
    pair.target_id = 500 + chain[k + 1];
    pair.fitness = 0.01;
    pair.transform = s * (sensor[chain[k + 1]].inverse() * sensor[chain[k]]).matrix() * s;
    writeThesisPair(dir / "pairs", pair);
  }
  const std::vector<MethodEstimate> loaded = loadEstimates(dir / "pairs", gt);
  ASSERT_EQ(loaded.size(), 1u);
  const Trajectory& t = loaded[0].trajectory;
  ASSERT_EQ(t.size(), chain.size());
  EXPECT_EQ(t.ids.front(), 500);
  EXPECT_EQ(t.ids[3], 504);
  for (std::size_t k = 0; k < chain.size(); ++k) expectPoseNear(t.poses[k], sensor[chain[k]], 1e-6);
  EXPECT_NEAR(t.timestamps[3], 10.0 + 4 / 15.0, 1e-6);

  const MethodEvaluation m = evaluateMethod(loaded[0], gt, {});
  EXPECT_EQ(m.association.size(), chain.size());
  EXPECT_LT(m.ate.translation.max, 1e-5);

  // A missing link breaks the chain: the error names the file after the gap.
  fs::remove(dir / "pairs" / "000510-000511.txt");
  try {
    loadEstimates(dir / "pairs", gt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000511-000512.txt: the chain is broken"), std::string::npos) << e.what();
  }
}

TEST(EvaluationThesisPairs, ThesisCarlaData) {
  LIDARLOC_REQUIRE_SHARED(data, "thesis-carla");
  EvaluationOptions options;
  options.drift.lengths = {10, 20, 30, 40, 50};
  const Evaluation e = evaluate({data / "icp_results"}, data, options);
  ASSERT_EQ(e.methods.size(), 1u);
  const MethodEvaluation& m = e.methods[0];
  EXPECT_EQ(m.association.size(), 100u);
  EXPECT_EQ(m.matched.ids.front(), 263);
  EXPECT_EQ(m.matched.ids.back(), 362);
  for (int axis = 0; axis < 6; ++axis) {
    EXPECT_TRUE(std::isfinite(m.thesis.mean_absolute[axis]));
    EXPECT_TRUE(std::isfinite(m.thesis.mean_squared[axis]));
  }
  // The thesis' ICP barely moves (<= 3 mm a pair) while the car drives 53.7 m, and it
  // turns about 1.08 deg a pair: the chain stays near the start and its heading drifts.
  EXPECT_EQ(e.ground_truth.trajectory.size(), 100u);
  EXPECT_GT(m.ate.translation.max, 50.0);
  EXPECT_LT(m.ate.translation.max, 54.0);
  EXPECT_GT(m.thesis.mean_absolute[kAxisYaw], 0.5);
  EXPECT_LT(m.thesis.mean_absolute[kAxisYaw], M_PI);
  EXPECT_NEAR(m.rpe.rotation.median / kRadiansPerDegree, 1.08, 0.05);
  EXPECT_LT(m.thesis.mean_absolute[kAxisRoll], 0.05);
  ASSERT_TRUE(m.drift.available());
  EXPECT_EQ(m.drift.per_length.size(), 5u);
  EXPECT_TRUE(std::isfinite(m.drift.translation_percent));
}

// ---------------------------------------------------------------- lidarloc run results
namespace {
// Two methods as `lidarloc run` writes them (pipeline/results/frames_csv.h) for the
// recording made by makeCarlaRecording(n = 20, first id 500).
fs::path makeRunResults(const fs::path& dir, const std::vector<Pose>& sensor) {
  const fs::path results = dir / "results";
  const std::string header =
      "frame_index,frame_id,timestamp,fitness,inlier_ratio,iterations,converged,points_in,points_used,time_ms,"
      "flagged,reason\n";
  std::vector<Pose> good = sensor, drifting = sensor;
  for (std::size_t k = 0; k < sensor.size(); ++k) {
    good[k].translation() += Eigen::Vector3d(0.01, 0, 0);
    drifting[k] = drifting[k] * yawPose(0, 0.02 * k, 0, 0);
  }
  std::vector<StampedPose> stamped;
  std::string frames_a = header, frames_b = header;
  for (std::size_t k = 0; k < sensor.size(); ++k) {
    const double t = 10.0 + k / 15.0;
    stamped.push_back({t, good[k]});
    char row[256];
    std::snprintf(row, sizeof row, "%zu,%zu,%.9f,0.01,0.9,12,1,1000,500,20.0,0,\n", k, 500 + k, t);
    frames_a += row;
    const bool flag = k == 7 || k == 8;
    std::snprintf(row, sizeof row, "%zu,%zu,%.9f,0.5,0.2,50,%d,1000,500,40.0,%d,%s\n", k, 500 + k, t, flag ? 0 : 1,
                  flag ? 1 : 0, flag ? "fitness" : "");
    frames_b += row;
  }
  fs::create_directories(results / "icp");
  fs::create_directories(results / "odometry");
  writeKittiPoses(results / "icp" / "poses_kitti.txt", good);
  writeTumPoses(results / "icp" / "poses_tum.txt", stamped);
  writeText(results / "icp" / "frames.csv", frames_a);
  writeText(
      results / "icp" / "run.json",
      R"({"method":"icp","parameters":{},"recording":{"path":"rec","layout":"carla","frames":20},)"
      R"("lidarloc_version":"0.1.0","totals":{"frames":20,"median_ms":20.0,"mean_ms":21.0,"hz":47.6,"failures":0}})");
  for (std::size_t k = 0; k < sensor.size(); ++k) stamped[k].pose = drifting[k];
  writeTumPoses(results / "odometry" / "poses_tum.txt", stamped);
  writeText(results / "odometry" / "frames.csv", frames_b);
  writeText(
      results / "odometry" / "run.json",
      R"({"method":"odometry","parameters":{},"recording":{"path":"rec","layout":"carla","frames":20},)"
      R"("lidarloc_version":"0.1.0","totals":{"frames":20,"median_ms":40.0,"mean_ms":41.0,"hz":24.4,"failures":2}})");
  return results;
}
}  // namespace

// loops.csv names frames by their row in frames.csv; the summary gives the accepted
// ones by frame id, as the poses and the figures know the frames.
TEST(EvaluationRunResults, ASlamRunsAcceptedLoopsByFrameId) {
  const fs::path dir = test::scratchDir() / "slam";
  std::string frames = "frame_index,frame_id,timestamp\n";
  for (int i = 0; i < 20; ++i) frames += std::to_string(i) + "," + std::to_string(500 + i) + ",0\n";
  writeText(dir / "frames.csv", frames);
  writeText(
      dir / "loops.csv",
      "query_frame,match_frame,accepted,verdict\n15,2,1,accepted\n17,3,0,\"ambiguous, twice\"\n19,0,1,accepted\n");
  const RunSummary run = readRunSummary(dir);
  EXPECT_EQ(run.loop_closures, (std::vector<std::pair<std::int64_t, std::int64_t>>{{515, 502}, {519, 500}}));

  writeText(dir / "loops.csv", "query_frame,match_frame,accepted\n20,2,1\n");
  const std::string beyond = test::errorOf([&] { readRunSummary(dir); });
  EXPECT_NE(beyond.find("frames.csv has 20 rows"), std::string::npos) << beyond;
  fs::remove(dir / "frames.csv");
  const std::string alone = test::errorOf([&] { readRunSummary(dir); });
  EXPECT_NE(alone.find("loops.csv"), std::string::npos) << alone;
  EXPECT_NE(alone.find("is missing"), std::string::npos) << alone;
}

TEST(EvaluationRunResults, EveryMethodOfARunFolder) {
  const fs::path dir = test::scratchDir();
  const std::vector<Pose> sensor = makeCarlaRecording(dir / "rec", 20, 500);
  const fs::path results = makeRunResults(dir, sensor);
  const Evaluation e = evaluate({results}, dir / "rec", {});
  ASSERT_EQ(e.methods.size(), 2u);
  const MethodEvaluation& icp = e.methods[0];
  const MethodEvaluation& odometry = e.methods[1];
  EXPECT_EQ(icp.method, "icp");
  EXPECT_EQ(icp.association.mode, AssociationMode::FrameId);
  EXPECT_EQ(icp.association.size(), 20u);
  EXPECT_NEAR(icp.thesis.mean_absolute[kAxisX], 0, 1e-6);  // origin alignment removes the constant offset
  ASSERT_TRUE(icp.run && icp.run->hz);
  EXPECT_DOUBLE_EQ(*icp.run->hz, 47.6);
  EXPECT_FALSE(icp.run->hasFailures());
  EXPECT_EQ(odometry.method, "odometry");
  EXPECT_GT(odometry.ate.translation.max, 0.3);
  ASSERT_TRUE(odometry.run);
  EXPECT_EQ(odometry.run->flagged, 2u);
  EXPECT_EQ(odometry.run->flag_reasons.at("fitness"), 2u);
  EXPECT_EQ(odometry.run->flagged_ids, (std::vector<std::int64_t>{507, 508}));

  const std::string md = metricsMarkdown(e);
  EXPECT_NE(md.find("| metric | unit | icp | odometry |"), std::string::npos) << md;
  // The best value per row in bold: the highest rate, the lowest error.
  EXPECT_NE(md.find("| Hz | Hz | **47.6** | 24.4 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| ATE max (origin) | m | **"), std::string::npos) << md;
  EXPECT_NE(md.find("The best value of each row is in bold."), std::string::npos) << md;
  EXPECT_NE(md.find("2 flagged of 20 (fitness 2); 2 not converged"), std::string::npos) << md;
  EXPECT_NE(md.find("wrapped to (-pi, pi]"), std::string::npos);

  // One method folder, and a method given as its TUM file, in one table.
  const Evaluation two = evaluate({results / "icp", results / "odometry" / "poses_tum.txt"}, dir / "rec", {});
  ASSERT_EQ(two.methods.size(), 2u);
  EXPECT_EQ(two.methods[1].method, "poses_tum");
  EXPECT_EQ(two.methods[1].association.mode, AssociationMode::Timestamp);
  EXPECT_NEAR(two.methods[1].ate.translation.rmse, odometry.ate.translation.rmse, 1e-6);

  writeEvaluation(e, dir / "out", {"eval"});
  const nlohmann::json j = nlohmann::json::parse(test::readText(dir / "out" / "metrics.json"));
  EXPECT_EQ(j["options"]["alignment"], "origin");
  EXPECT_EQ(j["methods"][1]["run"]["flagged_frames"], 2);
  EXPECT_TRUE(j["methods"][0]["thesis"]["yaw"].contains("mse_rad2"));
  EXPECT_TRUE(fs::exists(dir / "out" / "odometry" / "per_frame.csv"));
  const Trajectory written = loadTrajectoryFile(dir / "out" / "odometry" / "estimate_tum.txt");
  EXPECT_EQ(written.size(), 20u);
}

// ---------------------------------------------------------------- CLI
TEST(EvaluationCli, ThesisTableForTheThesisData) {
  LIDARLOC_REQUIRE_SHARED(data, "thesis-carla");
  const fs::path dir = test::scratchDir();
  const int rc = test::runCli(
      "eval " + (data / "icp_results").string() + " --gt " + data.string() + " --out " + (dir / "out").string(),
      dir / "cli");
  ASSERT_EQ(rc, 0) << test::readText(dir / "cli.err");
  const std::string table = test::readText(dir / "cli.out");
  for (const char* row : {"| AMx | m |", "| AMyaw | rad |", "| MSEx | m^2 |", "| MSEyaw | rad^2 |", "| ATE RMSE",
                          "| RPE RMSE", "| KITTI drift translation | % |", "| Hz | Hz |"})
    EXPECT_NE(table.find(row), std::string::npos) << row << "\n" << table;
  EXPECT_EQ(test::readText(dir / "out" / "metrics.md"), table);
  const nlohmann::json j = nlohmann::json::parse(test::readText(dir / "out" / "metrics.json"));
  EXPECT_EQ(j["methods"][0]["association"]["matched_poses"], 100);
  EXPECT_TRUE(j["methods"][0]["thesis"]["yaw"]["am_rad"].is_number());
  EXPECT_NE(j["conventions"]["angle_wrap"].get<std::string>().find("(-pi, pi]"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "out" / "metrics.csv"));
}

TEST(EvaluationCli, ErrorsAreClearAndWriteNothing) {
  const fs::path dir = test::scratchDir();
  makeCarlaRecording(dir / "rec", 20, 500);
  int rc = test::runCli(
      "eval " + (dir / "missing").string() + " --gt " + (dir / "rec").string() + " --out " + (dir / "out").string(),
      dir / "missing");
  EXPECT_NE(rc, 0);
  EXPECT_NE(test::readText(dir / "missing.err").find("missing: not found"), std::string::npos)
      << test::readText(dir / "missing.err");

  // Times that do not overlap the recording's.
  std::vector<StampedPose> late;
  for (int k = 0; k < 20; ++k) late.push_back({500.0 + k / 15.0, yawPose(k, 0, 0, 0)});
  writeTumPoses(dir / "late_tum.txt", late);
  rc = test::runCli("eval " + (dir / "late_tum.txt").string() + " --gt " + (dir / "rec").string() + " --out " +
                        (dir / "out").string(),
                    dir / "late");
  EXPECT_NE(rc, 0);
  const std::string err = test::readText(dir / "late.err");
  EXPECT_NE(err.find("too few poses match: 0 of 20"), std::string::npos) << err;
  EXPECT_NE(err.find("--t-max-diff"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
}
