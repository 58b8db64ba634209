// The `lidarloc` odometry on synthetic streets sampled by a ray-cast LIDAR (known
// motion) and on the shared MulRan keyframes.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "pipeline/common/error.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/odometry/lidarloc_odometry.h"
#include "tests/synthetic_lidar.h"
#include "tests/test_support.h"
#include "pipeline/geometry/angles.h"

namespace {

using namespace lidarloc;
using namespace lidarloc::test;

struct MotionError {
  double translation = 0;  // [m]
  double rotation = 0;     // [deg]
};

MotionError errorOf(const Pose& reference, const Pose& estimate) {
  const Pose e = reference.inverse() * estimate;
  return {e.translation().norm(), rotationAngle(e.linear()) * kDegreesPerRadian};
}

struct DriveRun {
  MotionError mean;      // of the relative motions
  double end_error = 0;  // [m] of the chained trajectory at the last frame
  double length = 0;     // [m] of the drive
};

// Runs the odometry over the sweeps of a drive, accepting every estimate.
DriveRun runDrive(const SyntheticDrive& drive, const std::vector<PointCloud>& sweeps, const nlohmann::json& params) {
  const auto odometry = createLidarlocOdometry(params);
  DriveRun run;
  Pose pose = drive.poses.front();
  for (std::size_t k = 0; k < sweeps.size(); ++k) {
    const FrameRegistration r = odometry->estimate(sweeps[k], drive.period * static_cast<double>(k));
    odometry->commit(r.motion);
    if (k == 0) continue;
    const MotionError e = errorOf(drive.poses[k - 1].inverse() * drive.poses[k], r.motion);
    run.mean.translation += e.translation / static_cast<double>(sweeps.size() - 1);
    run.mean.rotation += e.rotation / static_cast<double>(sweeps.size() - 1);
    run.length += (drive.poses[k].translation() - drive.poses[k - 1].translation()).norm();
    pose = pose * r.motion;
  }
  run.end_error = (pose.translation() - drive.poses.back().translation()).norm();
  return run;
}

// Sweep k of a drive: taken standing still at the frame pose, or (timed) while moving.
PointCloud sampleFrame(const SyntheticDrive& drive, const SyntheticStreet& street, std::size_t k, bool moving,
                       unsigned seed) {
  std::mt19937 rng(seed + static_cast<unsigned>(k));
  if (moving)
    return sampleSweep(
        street, LidarModel{}, [&](double t) { return drive.poseAt(k, t); }, true, rng);
  return sampleSweep(
      street, LidarModel{}, [&](double) { return drive.poses[k]; }, false, rng);
}

// Two standing sweeps of the street: at `first`, then after `motion` from it.
std::pair<PointCloud, PointCloud> standingPair(const SyntheticStreet& street, const Pose& first, const Pose& motion) {
  const LidarModel lidar;
  std::mt19937 rng(5);
  PointCloud a = sampleSweep(
      street, lidar, [&](double) { return first; }, false, rng);
  PointCloud b = sampleSweep(
      street, lidar, [&](double) { return first * motion; }, false, rng);
  return {std::move(a), std::move(b)};
}

std::vector<PointCloud> sampleDrive(const SyntheticDrive& drive, const SyntheticStreet& street, bool moving,
                                    unsigned seed) {
  std::vector<PointCloud> sweeps;
  for (std::size_t k = 0; k < drive.poses.size(); ++k) sweeps.push_back(sampleFrame(drive, street, k, moving, seed));
  return sweeps;
}

// A 40 m drive at 10 m/s through a street, standing sweeps, sampled when first used.
class StandingDrive {
 public:
  SyntheticDrive drive = SyntheticDrive::curvy(41, 10.0, 0.3, 1.8);
  SyntheticStreet street = SyntheticStreet::along(drive.poses, 7);

  const PointCloud& sweep(std::size_t k) const {
    if (sweeps_.at(k).empty()) sweeps_[k] = sampleFrame(drive, street, k, false, 11);
    return sweeps_[k];
  }
  const std::vector<PointCloud>& sweeps() const {
    for (std::size_t k = 0; k < sweeps_.size(); ++k) sweep(k);
    return sweeps_;
  }

 private:
  mutable std::vector<PointCloud> sweeps_ = std::vector<PointCloud>(drive.poses.size());
};
const StandingDrive& standingDrive() {
  static const StandingDrive d;
  return d;
}

TEST(LidarlocOdometry, FirstScanGivesIdentity) {
  const auto odometry = createLidarlocOdometry(nlohmann::json::object());
  EXPECT_EQ(odometry->name(), "lidarloc");
  const FrameRegistration r = odometry->estimate(standingDrive().sweep(0), 0.0);
  EXPECT_TRUE(r.motion.isApprox(Pose::Identity()));
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(r.points_in, standingDrive().sweep(0).size());
  EXPECT_GT(r.points_used, 100u);
  EXPECT_LT(r.points_used, r.points_in);
}

TEST(LidarlocOdometry, RecoversKnownRigidMotion) {
  const StandingDrive& d = standingDrive();
  const Pose first = d.drive.poses[5];
  const Pose motion = makePose(
      {0.9, 0.25, 0.05}, RollPitchYaw{0.5 * kRadiansPerDegree, -0.4 * kRadiansPerDegree, 4.0 * kRadiansPerDegree});
  const auto [a, b] = standingPair(d.street, first, motion);

  const auto odometry = createLidarlocOdometry(nlohmann::json::object());
  odometry->commit(odometry->estimate(a, 0.0).motion);
  const FrameRegistration r = odometry->estimate(b, 0.1);
  const MotionError e = errorOf(motion, r.motion);
  EXPECT_LT(e.translation, 0.02);
  EXPECT_LT(e.rotation, 0.05);
  EXPECT_TRUE(r.converged);
  EXPECT_GT(r.iterations, 1);
  EXPECT_GT(r.inlier_ratio, 0.8);
  EXPECT_LE(r.inlier_ratio, 1.0);
  EXPECT_GT(r.fitness, 0.0);
  EXPECT_LT(r.fitness, 0.25);  // m^2, mean squared distance to the nearest map point
  EXPECT_GT(r.time_ms, 0.0);
}

TEST(LidarlocOdometry, TracksSyntheticDrive) {
  const StandingDrive& d = standingDrive();
  const DriveRun run = runDrive(d.drive, d.sweeps(), nlohmann::json::object());
  EXPECT_LT(run.mean.translation, 0.01);
  EXPECT_LT(run.mean.rotation, 0.02);
  EXPECT_LT(run.end_error, 0.005 * run.length);  // the 0.5 % drift target
}

TEST(LidarlocOdometry, StartsAtSpeedWithoutMotionModel) {
  // 2.5 m between the first two sweeps and nothing to predict it from.
  const SyntheticDrive drive = SyntheticDrive::curvy(12, 25.0, 0.1, 1.8);
  const SyntheticStreet street = SyntheticStreet::along(drive.poses, 3);
  const DriveRun run = runDrive(drive, sampleDrive(drive, street, false, 4), nlohmann::json::object());
  EXPECT_LT(run.mean.translation, 0.02);
  EXPECT_LT(run.end_error, 0.005 * run.length);
}

TEST(LidarlocOdometry, DeskewingImprovesSkewedSweeps) {
  // 15 m/s and up to 0.5 rad/s: the sensor moves 1.5 m during each sweep.
  const SyntheticDrive drive = SyntheticDrive::curvy(30, 15.0, 0.5, 1.8);
  const SyntheticStreet street = SyntheticStreet::along(drive.poses, 9);
  const std::vector<PointCloud> sweeps = sampleDrive(drive, street, true, 10);
  ASSERT_TRUE(sweeps[0].hasTime());
  const DriveRun deskewed = runDrive(drive, sweeps, nlohmann::json::object());
  const DriveRun skewed = runDrive(drive, sweeps, {{"deskew", false}});
  EXPECT_LT(deskewed.mean.translation, 0.02);
  EXPECT_LT(deskewed.mean.rotation, 0.5 * skewed.mean.rotation);
  EXPECT_LT(deskewed.end_error, 0.5 * skewed.end_error);
  EXPECT_LT(deskewed.end_error, 0.01 * deskewed.length);
}

TEST(LidarlocOdometry, EstimateHasNoSideEffects) {
  const StandingDrive& d = standingDrive();
  const auto reference = createLidarlocOdometry(nlohmann::json::object());
  const auto probed = createLidarlocOdometry(nlohmann::json::object());
  for (std::size_t k = 0; k < 8; ++k) {
    const double t = 0.1 * static_cast<double>(k);
    const FrameRegistration expected = reference->estimate(d.sweep(k), t);
    reference->commit(expected.motion);
    // Estimating other scans in between, or the same one again, changes nothing.
    const FrameRegistration first = probed->estimate(d.sweep(k), t);
    probed->estimate(d.sweep(k + 5), t);
    const FrameRegistration again = probed->estimate(d.sweep(k), t);
    EXPECT_TRUE(first.motion.matrix() == expected.motion.matrix()) << "frame " << k;
    EXPECT_TRUE(again.motion.matrix() == expected.motion.matrix()) << "frame " << k;
    EXPECT_EQ(again.iterations, expected.iterations);
    probed->commit(again.motion);
  }
}

TEST(LidarlocOdometry, SameResultForAnyThreadCount) {
  const StandingDrive& d = standingDrive();
  const auto one = createLidarlocOdometry({{"threads", 1}});
  const auto two = createLidarlocOdometry({{"threads", 2}});
  for (std::size_t k = 0; k < 6; ++k) {
    const FrameRegistration a = one->estimate(d.sweep(k), 0.1 * static_cast<double>(k));
    const FrameRegistration b = two->estimate(d.sweep(k), 0.1 * static_cast<double>(k));
    EXPECT_TRUE(a.motion.matrix() == b.motion.matrix()) << "frame " << k;
    one->commit(a.motion);
    two->commit(b.motion);
  }
}

TEST(LidarlocOdometry, CommittedFallbackDrivesThePrediction) {
  // The runner may reject an estimate and commit its own motion instead; the odometry's
  // pose, and so the next result, must follow what was committed, not what it estimated.
  const StandingDrive& d = standingDrive();
  const auto odometry = createLidarlocOdometry(nlohmann::json::object());
  for (std::size_t k = 0; k < 4; ++k) odometry->commit(odometry->estimate(d.sweep(k), 0.1 * k).motion);
  const Pose truth_34 = d.drive.poses[3].inverse() * d.drive.poses[4];
  const FrameRegistration estimated = odometry->estimate(d.sweep(4), 0.4);
  ASSERT_LT(errorOf(truth_34, estimated.motion).translation, 0.02);
  // The runner commits a motion 0.8 m longer than the estimate.
  const Pose committed = truth_34 * makePose(Eigen::Vector3d(0.8, 0, 0), RollPitchYaw{});
  odometry->commit(committed);
  // The next scan sees only the ground: it fixes height, roll and pitch well, the
  // forward motion only weakly (the sampled ground has some texture), so the result
  // stays much nearer the prediction, which must be the committed motion (constant
  // velocity): with the estimate as prediction it would be about 1.0 m, not 1.4 m.
  PointCloud ground;
  const PointCloud& next = d.sweep(5);
  float lowest = 0;
  for (const auto& p : next.points) lowest = std::min(lowest, p.z());
  for (std::size_t i = 0; i < next.size(); ++i)
    if (next.points[i].z() < lowest + 0.1f) {
      ground.points.push_back(next.points[i]);
      ground.intensity.push_back(next.intensity[i]);
      if (next.hasTime()) ground.time.push_back(next.time[i]);
    }
  ASSERT_GT(ground.size(), 1000u);
  const FrameRegistration r = odometry->estimate(ground, 0.5);
  EXPECT_LT(r.motion.translation().x(), committed.translation().x() + 0.05);
  EXPECT_GT(r.motion.translation().x() - estimated.motion.translation().x(), 0.25)
      << "the committed motion was ignored";
}

TEST(LidarlocOdometry, RejectsBadInput) {
  const auto odometry = createLidarlocOdometry(nlohmann::json::object());
  try {
    odometry->estimate(PointCloud{}, 0.0);
    FAIL() << "an empty scan must throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("empty scan"), std::string::npos) << e.what();
  }
  PointCloud far;
  far.points = {Eigen::Vector3f(500, 0, 0), Eigen::Vector3f(0, 600, 0)};
  far.intensity = {0, 0};
  try {
    odometry->estimate(far, 0.0);
    FAIL() << "a scan with no point in range must throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("range"), std::string::npos) << e.what();
  }
  PointCloud mistimed = standingDrive().sweep(0);
  mistimed.time.assign(3, 0.0f);
  EXPECT_THROW(odometry->estimate(mistimed, 0.0), Error);
  EXPECT_THROW(odometry->commit(Pose::Identity()), Error);  // nothing estimated yet
  EXPECT_THROW(odometry->estimate(standingDrive().sweep(0), std::nan("")), Error);
}

TEST(LidarlocOdometry, RecoversATurnOf30DegreesBetweenScans) {
  // Keyframes far apart: a 30 degree turn and 2 m between two scans, with no motion
  // model yet. From the prediction (zero motion) the alignment fails; one of the turns
  // about the vertical axis finds it.
  const StandingDrive& d = standingDrive();
  const Pose first = d.drive.poses[20];
  const Pose motion = makePose({2.0, 0.5, 0.0}, RollPitchYaw{0, 0, 30.0 * kRadiansPerDegree});
  const std::pair<PointCloud, PointCloud> scans = standingPair(d.street, first, motion);
  auto pair = [&](const nlohmann::json& params) {
    const auto odometry = createLidarlocOdometry(params);
    odometry->commit(odometry->estimate(scans.first, 0.0).motion);
    return odometry->estimate(scans.second, 0.5);
  };
  const FrameRegistration recovered = pair(nlohmann::json::object());
  const MotionError e = errorOf(motion, recovered.motion);
  EXPECT_LT(e.translation, 0.05);
  EXPECT_LT(e.rotation, 0.1);
  EXPECT_TRUE(recovered.converged);
  EXPECT_NE(recovered.start, "prediction");
  EXPECT_GT(recovered.inlier_ratio, 0.8);
  const FrameRegistration alone = pair({{"recovery", false}});
  EXPECT_EQ(alone.start, "prediction");
  EXPECT_TRUE(!alone.converged || alone.inlier_ratio < 0.8 || errorOf(motion, alone.motion).rotation > 1)
      << "the case needs recovery";
}

TEST(LidarlocOdometry, SmallSceneKeepsEnoughPointsAtItsOwnScale) {
  // A parking garage 40 x 24 m (walls, a grid of pillars, parked cars), walked at 1 m
  // a scan with a 40 degree turn halfway: at the street's voxel (max_range / 100 = 1 m)
  // it keeps a few hundred points; the voxel derived from the first scan keeps enough.
  // The turn is beyond the prediction: without recovery the walk is lost there.
  std::vector<SceneBox> boxes = {{{0, 12.5}, {20.5, 0.5, 1.5}},
                                 {{0, -12.5}, {20.5, 0.5, 1.5}},
                                 {{20.5, 0}, {0.5, 12.5, 1.5}},
                                 {{-20.5, 0}, {0.5, 12.5, 1.5}}};
  std::vector<ScenePole> pillars;
  for (double x = -18; x <= 18; x += 6)
    for (double y : {-8.0, 0.0, 8.0})
      if (y != 0) pillars.push_back({{x, y}, 0.3, 3.0});
  for (double x : {-15.0, -9.5, -2.0, 4.0, 13.0}) boxes.push_back({{x, 5.5 - std::fmod(x + 20, 3.0)}, {2.2, 0.9, 0.7}});
  for (double x : {-12.0, 1.5, 10.0}) boxes.push_back({{x, -5.0}, {2.2, 0.9, 0.75}, 0.2});
  const SyntheticStreet garage = SyntheticStreet::of(boxes, pillars);
  LidarModel lidar;
  lidar.lowest_elevation_deg = -30;
  lidar.highest_elevation_deg = 30;
  std::vector<Pose> poses;
  for (int k = 0; k < 12; ++k)
    poses.push_back(makePose({-8.0 + k, 0.5 * (k >= 6 ? k - 6 : 0), 1.2},
                             RollPitchYaw{0, 0, (k >= 6 ? 40.0 : 0.0) * kRadiansPerDegree}));
  auto walk = [&](const nlohmann::json& params, std::size_t& points_used, double& voxel) {
    const auto odometry = createLidarlocOdometry(params);
    std::mt19937 rng(3);
    double worst = 0;
    Pose estimate = poses[0];
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const PointCloud scan = sampleSweep(
          garage, lidar, [&](double) { return poses[k]; }, false, rng);
      const FrameRegistration r = odometry->estimate(scan, 0.5 * static_cast<double>(k));
      odometry->commit(r.motion);
      if (k == 0) continue;
      points_used = r.points_used;
      estimate = estimate * r.motion;
      worst = std::max(worst, errorOf(poses[k], estimate).translation);
    }
    voxel = odometry->parameters().at("voxel_size").get<double>();
    return worst;
  };
  std::size_t derived_points = 0, street_points = 0;
  double derived_voxel = 0, street_voxel = 0;
  const double derived = walk(nlohmann::json::object(), derived_points, derived_voxel);
  const double street = walk({{"voxel_size", 1.0}}, street_points, street_voxel);
  std::size_t unrecovered_points = 0;
  double unrecovered_voxel = 0;
  const double unrecovered = walk({{"recovery", false}}, unrecovered_points, unrecovered_voxel);
  EXPECT_GT(unrecovered, 0.5) << "m: the turn needs recovery";
  EXPECT_LE(derived_voxel, 0.5);
  EXPECT_EQ(street_voxel, 1.0);
  EXPECT_GE(derived_points, 1000u);
  EXPECT_LT(street_points, 600u);
  EXPECT_LT(derived, 0.1) << "m, worst position error along the walk";
  std::printf(
      "garage: derived voxel %.3f m, %zu points, worst %.3f m; 1 m voxel: %zu points, worst %.3f m; "
      "without recovery: worst %.3f m\n",
      derived_voxel, derived_points, derived, street_points, street, unrecovered);
}

TEST(LidarlocOdometry, ParametersAreValidatedAndReported) {
  try {
    createLidarlocOdometry({{"max_rnage", 50}});
    FAIL() << "an unknown parameter must throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_rnage"), std::string::npos) << e.what();
  }
  EXPECT_THROW(createLidarlocOdometry({{"max_range", -1}}), Error);
  EXPECT_THROW(createLidarlocOdometry({{"max_range", 10}, {"min_range", 20}}), Error);
  EXPECT_THROW(createLidarlocOdometry({{"deskew", "yes"}}), Error);
  EXPECT_THROW(createLidarlocOdometry({{"threads", 1.5}}), Error);
  EXPECT_THROW(createLidarlocOdometry({{"convergence", "small"}}), Error);
  EXPECT_THROW(createLidarlocOdometry({{"max_points_per_voxel", 1000}}), Error);

  const auto odometry = createLidarlocOdometry({{"max_range", 80.0}, {"threads", 1}});
  const nlohmann::json reported = odometry->parameters();
  EXPECT_DOUBLE_EQ(reported.at("max_range").get<double>(), 80.0);
  EXPECT_DOUBLE_EQ(reported.at("voxel_size").get<double>(), 0.8);  // derived: max_range / 100
  EXPECT_EQ(reported.at("threads").get<int>(), 1);
  EXPECT_EQ(LidarlocOdometryParams::fromJson(reported).toJson(), reported);
}

TEST(LidarlocOdometryShared, MulranKeyframesWithinTargets) {
  LIDARLOC_REQUIRE_SHARED(dir, "mulran-kaist03");
  const Recording recording = Recording::open(dir);
  ASSERT_TRUE(recording.hasGroundTruth());
  const auto odometry = createLidarlocOdometry(nlohmann::json::object());
  MotionError mean;
  for (std::size_t i = 0; i < recording.size(); ++i) {
    const Frame frame = recording.load(i);
    const FrameRegistration r = odometry->estimate(frame.cloud, frame.info.timestamp);
    odometry->commit(r.motion);
    if (i == 0) continue;
    EXPECT_TRUE(r.converged) << "keyframe " << i;
    const MotionError e = errorOf(recording.info(i - 1).ground_truth->inverse() * *frame.info.ground_truth, r.motion);
    mean.translation += e.translation / static_cast<double>(recording.size() - 1);
    mean.rotation += e.rotation / static_cast<double>(recording.size() - 1);
  }
  // The targets (KISS-ICP v1.2.3 reaches 2.6 cm and 0.059 deg on these keyframes).
  EXPECT_LT(mean.translation, 0.025);
  EXPECT_LT(mean.rotation, 0.06);
}

}  // namespace
