#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "pipeline/geometry/carla.h"
#include "pipeline/geometry/pose.h"
#include "pipeline/geometry/angles.h"

using namespace lidarloc;

namespace {

CarlaTransform randomCarla(std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(-100, 100), ang(-170, 170), small(-80, 80);
  return {pos(rng), pos(rng), pos(rng), ang(rng), small(rng), ang(rng)};
}
}  // namespace

TEST(Pose, RollPitchYawRoundTrip) {
  const RollPitchYaw rpy{0.3, -0.4, 2.5};
  const RollPitchYaw back = rpyFromRotation(rotationFromRPY(rpy));
  EXPECT_NEAR(back.roll, rpy.roll, 1e-12);
  EXPECT_NEAR(back.pitch, rpy.pitch, 1e-12);
  EXPECT_NEAR(back.yaw, rpy.yaw, 1e-12);
}

TEST(Pose, EulerOrderIsZYX) {
  // R = Rz(yaw) Ry(pitch) Rx(roll): a pure yaw of 90 degrees maps x to y.
  const Eigen::Matrix3d r = rotationFromRPY({0, 0, M_PI / 2});
  EXPECT_TRUE((r * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  // Roll is applied first (innermost), yaw last.
  const RollPitchYaw rpy{0.2, 0.3, 0.4};
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                   Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                                   Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(rotationFromRPY(rpy).isApprox(expected, 1e-12));
}

TEST(Pose, WrapAngle) {
  EXPECT_NEAR(wrapAngle(3 * M_PI / 2), -M_PI / 2, 1e-12);
  EXPECT_NEAR(wrapAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrapAngle(M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrapAngle(179 * kRadiansPerDegree - (-179 * kRadiansPerDegree)), -2 * kRadiansPerDegree, 1e-12);
}

TEST(Pose, KittiLineRoundTrip) {
  const Pose p = makePose({1.5, -2.25, 3.0}, RollPitchYaw{0.1, 0.2, -0.3});
  const Pose q = parseKittiLine(toKittiLine(p));
  EXPECT_TRUE(q.isApprox(p, 1e-8));
}

TEST(Pose, KittiLineErrors) {
  EXPECT_THROW(parseKittiLine("1 0 0 0 0 1 0 0 0 0 1"), std::invalid_argument);
  EXPECT_THROW(parseKittiLine("1 0 0 0 0 1 0 0 0 0 1 x"), std::invalid_argument);
  EXPECT_THROW(parseKittiLine("2 0 0 0 0 1 0 0 0 0 1 0"), std::invalid_argument);
  EXPECT_THROW(parseKittiLine("1 0 0 0 0 1 0 0 0 0 1 nan"), std::invalid_argument);
  try {
    parseKittiLine("1 2 3");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("got 3"), std::string::npos);
  }
}

TEST(Pose, TumLineRoundTrip) {
  const Pose p = makePose({1, 2, 3}, RollPitchYaw{-0.5, 0.1, 3.0});
  const StampedPose s = parseTumLine(toTumLine(12.5, p));
  EXPECT_DOUBLE_EQ(s.timestamp, 12.5);
  EXPECT_TRUE(s.pose.isApprox(p, 1e-7));
  EXPECT_THROW(parseTumLine("1 2 3 4 0 0 0"), std::invalid_argument);
  EXPECT_THROW(parseTumLine("1 2 3 4 0 0 0 2"), std::invalid_argument);
}

// The TUM format's order, "timestamp tx ty tz qx qy qz qw", against values written by
// hand: a 45 degree yaw is qz = sin(22.5 deg), qw = cos(22.5 deg). A round trip alone
// would pass with the reader and the writer both in another order.
TEST(Pose, TumLineIsXyzwAsTheFormatDefines) {
  const StampedPose s = parseTumLine("7.25 1 2 3 0 0 0.3826834 0.9238795");
  EXPECT_DOUBLE_EQ(s.timestamp, 7.25);
  EXPECT_TRUE(s.pose.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_NEAR(s.pose.linear()(0, 0), std::sqrt(0.5), 1e-6);
  EXPECT_NEAR(s.pose.linear()(1, 0), std::sqrt(0.5), 1e-6);  // x axis turned towards +y
  EXPECT_NEAR(s.pose.linear()(2, 2), 1, 1e-6);
  double t, x, y, z, qx, qy, qz, qw;
  const std::string line = toTumLine(7.25, makePose({1, 2, 3}, RollPitchYaw{0, 0, M_PI / 4}));
  ASSERT_EQ(std::sscanf(line.c_str(), "%lf %lf %lf %lf %lf %lf %lf %lf", &t, &x, &y, &z, &qx, &qy, &qz, &qw), 8);
  EXPECT_NEAR(qx, 0, 1e-9);
  EXPECT_NEAR(qy, 0, 1e-9);
  EXPECT_NEAR(qz, 0.3826834, 1e-7);
  EXPECT_NEAR(qw, 0.9238795, 1e-7);
}

TEST(Pose, QuaternionHasNonNegativeW) {
  const Pose p = makePose({0, 0, 0}, RollPitchYaw{0, 0, 3.1});
  EXPECT_GE(quaternionOf(p).w(), 0.0);
  const Pose q = makePose({0, 0, 0}, RollPitchYaw{0, 0, -3.1});
  EXPECT_GE(quaternionOf(q).w(), 0.0);
}

TEST(Carla, ForwardAxisMatchesCarlaDefinition) {
  const double p = 20, y = 35, r = 10;
  const Eigen::Vector3d forward = carlaRotationMatrix(p, y, r).col(0);
  const Eigen::Vector3d expected(std::cos(p * kRadiansPerDegree) * std::cos(y * kRadiansPerDegree),
                                 std::cos(p * kRadiansPerDegree) * std::sin(y * kRadiansPerDegree),
                                 std::sin(p * kRadiansPerDegree));
  EXPECT_TRUE(forward.isApprox(expected, 1e-12));
  EXPECT_NEAR(carlaRotationMatrix(0, 0, 0).determinant(), 1.0, 1e-12);
}

TEST(Carla, PositiveYawTurnsRightPositivePitchIsNoseUp) {
  // CARLA yaw +90: forward becomes CARLA +y, which is to the right. In our frame
  // (y left) the vehicle must then face -y.
  const Pose yawed = poseFromCarla({0, 0, 0, 0, 0, 90});
  EXPECT_TRUE((yawed.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d(0, -1, 0), 1e-12));
  const Pose pitched = poseFromCarla({0, 0, 0, 0, 30, 0});
  EXPECT_GT((pitched.linear() * Eigen::Vector3d::UnitX()).z(), 0.4);
}

TEST(Carla, EulerSignsDerivedFromConjugation) {
  std::mt19937 rng(7);
  for (int i = 0; i < 100; ++i) {
    const CarlaTransform c = randomCarla(rng);
    const RollPitchYaw rpy = rpyFromRotation(poseFromCarla(c).linear());
    EXPECT_NEAR(wrapAngle(rpy.roll - c.roll * kRadiansPerDegree), 0, 1e-9);
    EXPECT_NEAR(wrapAngle(rpy.pitch + c.pitch * kRadiansPerDegree), 0, 1e-9);
    EXPECT_NEAR(wrapAngle(rpy.yaw + c.yaw * kRadiansPerDegree), 0, 1e-9);
  }
}

TEST(Carla, SensedPointLandsOnMirroredWorldPoint) {
  // A sensor on a vehicle, both at known CARLA transforms, sees a point in its own
  // (left-handed) frame. CARLA's own arithmetic gives the world point; after
  // converting pose, mount and point to our frame, we must land on its mirror image.
  std::mt19937 rng(11);
  for (int i = 0; i < 100; ++i) {
    const CarlaTransform vehicle = randomCarla(rng);
    const CarlaTransform mount{0.5, -0.2, 2.4, 1.0, -3.0, 4.0};
    const Eigen::Vector3d local_carla(12.0, -3.5, 1.25);

    const Eigen::Matrix3d mv = carlaRotationMatrix(vehicle.pitch, vehicle.yaw, vehicle.roll);
    const Eigen::Matrix3d mm = carlaRotationMatrix(mount.pitch, mount.yaw, mount.roll);
    const Eigen::Vector3d in_vehicle = mm * local_carla + Eigen::Vector3d(mount.x, mount.y, mount.z);
    const Eigen::Vector3d world_carla = mv * in_vehicle + Eigen::Vector3d(vehicle.x, vehicle.y, vehicle.z);

    const Pose sensor = poseFromCarla(vehicle) * poseFromCarla(mount);
    const Eigen::Vector3d world_ours = sensor * mirrorY(local_carla);
    EXPECT_TRUE(world_ours.isApprox(mirrorY(world_carla), 1e-9)) << i;
  }
}

TEST(Carla, PoseRoundTrip) {
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const CarlaTransform c = randomCarla(rng);
    const CarlaTransform back = carlaFromPose(poseFromCarla(c));
    EXPECT_NEAR(back.x, c.x, 1e-9);
    EXPECT_NEAR(back.y, c.y, 1e-9);
    EXPECT_NEAR(back.z, c.z, 1e-9);
    EXPECT_NEAR(wrapAngle((back.roll - c.roll) * kRadiansPerDegree), 0, 1e-9);
    EXPECT_NEAR(wrapAngle((back.pitch - c.pitch) * kRadiansPerDegree), 0, 1e-9);
    EXPECT_NEAR(wrapAngle((back.yaw - c.yaw) * kRadiansPerDegree), 0, 1e-9);
  }
}

TEST(Pose, InterpolationIsLinearInTranslationAndSlerpInRotation) {
  const Pose a = makePose(Eigen::Vector3d(0, 0, 0), RollPitchYaw{0, 0, 0});
  const Pose b = makePose(Eigen::Vector3d(2, -4, 6), RollPitchYaw{0, 0, M_PI / 2});
  const Pose quarter = interpolatePose(a, b, 0.25);
  EXPECT_TRUE(quarter.translation().isApprox(Eigen::Vector3d(0.5, -1, 1.5)));
  EXPECT_NEAR(rpyFromRotation(quarter.rotation()).yaw, M_PI / 8, 1e-12);
  EXPECT_TRUE(interpolatePose(a, b, 0).isApprox(a));
  EXPECT_TRUE(interpolatePose(a, b, 1).isApprox(b));
}
