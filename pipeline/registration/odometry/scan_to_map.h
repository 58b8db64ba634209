#pragma once
// Robust Gauss-Newton alignment of a scan to the local map. Each iteration searches
// the nearest map point of every source point and reduces the normal equations in
// parallel (deterministically: the same result for any thread count).
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/registration/odometry/local_map.h"

namespace lidarloc::odometry {

struct AlignmentSettings {
  float max_correspondence_distance = 1;  // [m]
  double kernel_scale = 0.3;              // Geman-McClure scale [m]
  int max_iterations = 100;
  double convergence_step = 1e-4;  // stop when the update's twist norm falls below
  bool point_to_plane = true;      // planar map voxels give point-to-plane residuals
};

struct AlignmentResult {
  Pose motion = Pose::Identity();  // from the previous pose: the sensor pose is previous * motion
  int iterations = 0;
  bool converged = false;
  std::size_t correspondences = 0;   // of the last iteration
  double mean_squared_distance = 0;  // point-to-point, over those correspondences [m^2]
};

// source: points in the sensor frame; previous: the last sensor pose in the map;
// predicted: the predicted motion from there. Optimising the motion itself (rather
// than the pose) keeps it exactly rigid however long the trajectory grows.
AlignmentResult alignToMap(const std::vector<Eigen::Vector3f>& source, const LocalMap& map, const Pose& previous,
                           const Pose& predicted, const AlignmentSettings& settings);

}  // namespace lidarloc::odometry
