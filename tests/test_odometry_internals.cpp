// The odometry's building blocks on their own: voxel keys, the voxel hash, the SE(3)
// exponential and logarithm, and the local map's storage, planes and search.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <vector>

#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/registration/odometry/voxel_index.h"

namespace lidarloc::odometry {
namespace {

TEST(VoxelKeys, PackAndUnpackEveryAxisWithItsSign) {
  for (const Eigen::Vector3i& v : {Eigen::Vector3i(0, 0, 0), Eigen::Vector3i(-1, 2, -3),
                                   Eigen::Vector3i(1048575, -1048576, 12345), Eigen::Vector3i(-7, -7, 7)})
    EXPECT_EQ(unpackVoxel(packVoxel(v.x(), v.y(), v.z())), v) << v.transpose();
  // Keys of different voxels differ, and no key collides with the table's empty mark.
  EXPECT_NE(packVoxel(1, 0, 0), packVoxel(0, 1, 0));
  EXPECT_NE(packVoxel(0, 0, 1), packVoxel(0, 1, 0));
  EXPECT_EQ(packVoxel(-1, -1, -1) >> 63, 0u);
  // Coordinates are floored, so that a voxel is a half-open cell on both sides of zero.
  EXPECT_EQ(voxelOf({-0.1f, 0.1f, -2.0f}, 1.0f), Eigen::Vector3i(-1, 0, -2));
  EXPECT_EQ(voxelOf({0.99f, -1.01f, 2.5f}, 2.0f), Eigen::Vector3i(1, -3, 5));
}

TEST(VoxelIndex, FindsInsertsAssignsAndErasesThroughGrowth) {
  VoxelIndex index;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> coordinate(-500, 500);
  std::vector<VoxelKey> keys;
  for (int i = 0; i < 20000; ++i) {
    const VoxelKey key = packVoxel(coordinate(rng), coordinate(rng), coordinate(rng));
    if (index.findOrInsert(key, static_cast<std::uint32_t>(keys.size())) == VoxelIndex::kAbsent) keys.push_back(key);
  }
  ASSERT_EQ(index.size(), keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) ASSERT_EQ(index.find(keys[i]), i);
  // A key already there keeps its value.
  EXPECT_EQ(index.findOrInsert(keys[5], 99), 5u);
  index.assign(keys[7], 70000);
  EXPECT_EQ(index.find(keys[7]), 70000u);
  // Erasing every other key leaves the rest reachable (backward shifting, no tombstones).
  for (std::size_t i = 0; i < keys.size(); i += 2) index.erase(keys[i]);
  EXPECT_EQ(index.size(), keys.size() / 2);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const std::uint32_t expected = i % 2 == 0 ? VoxelIndex::kAbsent : i == 7 ? 70000u : static_cast<std::uint32_t>(i);
    ASSERT_EQ(index.find(keys[i]), expected) << i;
  }
  index.clear();
  EXPECT_EQ(index.size(), 0u);
  EXPECT_EQ(index.find(keys[1]), VoxelIndex::kAbsent);
}

double poseDifference(const Pose& a, const Pose& b) { return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff(); }

TEST(Se3, ExpAndLogInvertEachOther) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int i = 0; i < 200; ++i) {
    Vector6d twist;
    for (int k = 0; k < 6; ++k) twist[k] = 3 * unit(rng);
    // Rotations up to just below pi, where the logarithm is still unique.
    const double angle = twist.tail<3>().norm();
    if (angle > 3.1) twist.tail<3>() *= 3.1 / angle;
    const Pose pose = se3Exp(twist);
    EXPECT_NEAR((pose.linear().transpose() * pose.linear() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
    EXPECT_LT((se3Log(pose) - twist).norm(), 1e-9) << twist.transpose();
    EXPECT_LT(poseDifference(se3Exp(se3Log(pose)), pose), 1e-9);
  }
  // Tiny rotations (the series expansions) and pure translations.
  Vector6d small;
  small << 0.3, -0.2, 0.1, 1e-9, -2e-9, 5e-10;
  EXPECT_LT((se3Log(se3Exp(small)) - small).norm(), 1e-12);
  Vector6d shift = Vector6d::Zero();
  shift.head<3>() = Eigen::Vector3d(1, 2, 3);
  EXPECT_LT((se3Exp(shift).translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
  EXPECT_LT(poseDifference(se3Exp(Vector6d::Zero()), Pose::Identity()), 1e-15);
}

// Points every 5 cm on the plane z = 0.3 over 4 m x 4 m.
std::vector<Eigen::Vector3f> floorPoints() {
  std::vector<Eigen::Vector3f> points;
  for (float x = -2; x < 2; x += 0.05f)
    for (float y = -2; y < 2; y += 0.05f) points.emplace_back(x, y, 0.3f);
  return points;
}

TEST(LocalMap, KeepsPointsApartFitsPlanesAndFindsTheNearest) {
  LocalMap map(1.0f, 16);
  EXPECT_TRUE(map.empty());
  const std::vector<Eigen::Vector3f> points = floorPoints();
  map.add(points);
  EXPECT_EQ(map.voxelCount(), 16u);  // 4 x 4 voxels of 1 m, one layer
  EXPECT_LE(map.pointCount(), 16u * 16u);
  EXPECT_GT(map.pointCount(), 16u * 8u);
  // Adding the same points again adds nothing: they are too close to those stored.
  const std::size_t stored = map.pointCount();
  map.add(points);
  EXPECT_EQ(map.pointCount(), stored);
  EXPECT_GT(map.memoryBytes(), stored * sizeof(Eigen::Vector3f));

  LocalMap::Neighbor neighbor;
  ASSERT_TRUE(map.nearest({0.51f, -0.49f, 0.4f}, 0.5f, neighbor));
  EXPECT_NEAR(neighbor.point.z(), 0.3f, 1e-6);
  EXPECT_NEAR(neighbor.distance2, (neighbor.point - Eigen::Vector3f(0.51f, -0.49f, 0.4f)).squaredNorm(), 1e-6);
  // The nearest point is the true nearest among all stored points, across voxel borders.
  float best = 1e9f;
  for (float x = -2; x < 2; x += 0.05f)
    for (float y = -2; y < 2; y += 0.05f) {
      LocalMap::Neighbor n;
      if (map.nearest({x, y, 0.3f}, 0.01f, n))
        best = std::min(best, (n.point - Eigen::Vector3f(0.51f, -0.49f, 0.4f)).squaredNorm());
    }
  EXPECT_NEAR(neighbor.distance2, best, 1e-6);
  EXPECT_FALSE(map.nearest({0, 0, 3.0f}, 0.5f, neighbor));  // nothing within 0.5 m

  // Every voxel's plane is z = 0.3.
  ASSERT_TRUE(map.nearest({1.5f, 1.5f, 0.3f}, 0.2f, neighbor));
  const Eigen::Vector4f plane = map.plane(neighbor.voxel);
  EXPECT_NEAR(std::abs(plane.z()), 1.0f, 1e-4);
  EXPECT_NEAR(plane.head<3>().dot(Eigen::Vector3f(0.7f, -1.1f, 0.3f)) + plane.w(), 0.0f, 1e-4);

  // Cropping to 1.5 m around a corner keeps only the voxels there, and they still work.
  map.removeFarFrom({1.5f, 1.5f, 0.3f}, 1.5f);
  EXPECT_LT(map.voxelCount(), 16u);
  EXPECT_GT(map.voxelCount(), 0u);
  EXPECT_FALSE(map.nearest({-1.5f, -1.5f, 0.3f}, 0.5f, neighbor));
  ASSERT_TRUE(map.nearest({1.5f, 1.5f, 0.3f}, 0.2f, neighbor));
  EXPECT_NEAR(std::abs(map.plane(neighbor.voxel).z()), 1.0f, 1e-4);
  map.clear();
  EXPECT_TRUE(map.empty());
  EXPECT_EQ(map.pointCount(), 0u);
}

// The plane of a voxel, fitted from the moments the map keeps per voxel, equals a fit
// of every point of the voxel and its 26 neighbours, also kilometres from the origin.
TEST(LocalMap, PlaneEqualsADirectFitOfTheNeighbourhood) {
  LocalMap map(1.0f, 255);  // room for every point below: spacing 0.1 m, thinning at 0.063 m
  const Eigen::Vector3d offset(5000.25, -3000.5, 40.0);
  std::vector<Eigen::Vector3f> points;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> noise(-0.01, 0.01);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      const double x = -2 + 0.1 * i, y = -2 + 0.1 * j;
      points.push_back((offset + Eigen::Vector3d(x, y, 0.2 * x + 0.1 * y + noise(rng))).cast<float>());
    }
  map.add(points);
  ASSERT_EQ(map.pointCount(), points.size());

  LocalMap::Neighbor neighbor;
  ASSERT_TRUE(map.nearest(points[20 * 40 + 20], 0.01f, neighbor));
  const Eigen::Vector3i centre = voxelOf(neighbor.point, 1.0f);
  std::vector<Eigen::Vector3d> around;
  for (const Eigen::Vector3f& p : points)
    if ((voxelOf(p, 1.0f) - centre).cwiseAbs().maxCoeff() <= 1) around.push_back(p.cast<double>() - offset);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : around) mean += p;
  mean /= static_cast<double>(around.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : around) covariance += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d normal =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance / static_cast<double>(around.size()))
          .eigenvectors()
          .col(0);

  const Eigen::Vector4f plane = map.plane(neighbor.voxel);
  const double sign = plane.head<3>().cast<double>().dot(normal) < 0 ? -1.0 : 1.0;
  EXPECT_LT((sign * plane.head<3>().cast<double>() - normal).norm(), 1e-5);
  // Offsets compared at the neighbourhood's mean, where float keeps centimetres apart.
  EXPECT_NEAR(plane.head<3>().cast<double>().dot(offset + mean) + plane.w(), 0.0, 2e-3);
  EXPECT_NEAR(std::abs(normal.z()), 1 / std::sqrt(1 + 0.04 + 0.01), 1e-3);
}

// A floor over x in [-2, 1) with a wall at x = 1.5 beside it: the plane of a floor
// voxel next to the wall is not the floor while the wall is there, and is again once
// the wall's voxels have been cropped away.
TEST(LocalMap, PlanesFollowAddedPointsAndRemovedVoxels) {
  LocalMap map(1.0f, 16);
  std::vector<Eigen::Vector3f> floor, wall;
  for (float x = -2; x < 1; x += 0.05f)
    for (float y = -2; y < 2; y += 0.05f) floor.emplace_back(x, y, 0.3f);
  for (float y = -2; y < 2; y += 0.05f)
    for (float z = 0; z < 1; z += 0.05f) wall.emplace_back(1.5f, y, z);
  const Eigen::Vector3f beside_wall(0.5f, -0.5f, 0.3f);
  auto planeBesideWall = [&] {
    LocalMap::Neighbor neighbor;
    EXPECT_TRUE(map.nearest(beside_wall, 0.2f, neighbor));
    return map.plane(neighbor.voxel);
  };
  auto isFloor = [](const Eigen::Vector4f& plane) {
    return std::abs(plane.z()) > 0.999f && std::abs(std::abs(plane.w()) - 0.3f) < 1e-3f;
  };

  map.add(floor);
  EXPECT_TRUE(isFloor(planeBesideWall()));
  map.add(wall);
  EXPECT_FALSE(isFloor(planeBesideWall()));
  // Seen from x = -10, the floor's voxels lie within 11.2 m and the wall's beyond 11.4 m.
  const std::size_t voxels = map.voxelCount();
  map.removeFarFrom({-10.0f, 0.0f, 0.3f}, 11.3f);
  EXPECT_EQ(map.voxelCount(), voxels - 4);
  EXPECT_TRUE(isFloor(planeBesideWall()));
}

}  // namespace
}  // namespace lidarloc::odometry
