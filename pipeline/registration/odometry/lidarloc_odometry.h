#pragma once
// `lidarloc`: our own scan-to-map LIDAR odometry, in the class of KISS-ICP.
//
// Per scan: range crop and voxel downsampling at two resolutions (one pass), a
// constant-velocity prediction (scaled by the frame interval), deskewing when points
// carry times, and robust Gauss-Newton alignment of the coarse points to a local map
// kept in a voxel hash. Map voxels that are planar give point-to-plane residuals, the
// others point-to-point. The correspondence distance and the robust kernel adapt to
// how far the motion has deviated from the prediction so far. An alignment that fails
// (does not converge, or leaves too few points within a voxel of the map) is tried
// again from other starts before it is given up: zero motion, a wide basin, and turns
// about the sensor's vertical axis; FrameRegistration::start says which one won.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/registration/registration.h"

namespace lidarloc {

// The defaults are those of the "lidarloc" section of assets/config/registration.json,
// where each is documented, and only there: fromJson() fills this from them.
struct LidarlocOdometryParams {
  double max_range{};  // [m] points farther away are dropped; the map keeps this radius
  double min_range{};  // [m] points closer are dropped (vehicle body)
  // [m] map voxel; the map stores points at 1/2 of it and registers points at 3/2 of
  // it. 0 derives it from the data: max_range / 100, halved until the first scan keeps
  // 1000 registration points (not below 5 cm).
  double voxel_size{};
  int max_points_per_voxel{};
  double initial_threshold{};  // [m] correspondence scale until motion has been observed
  double min_motion{};         // [m] prediction errors below this do not adapt the threshold
  int max_iterations{};
  double convergence{};   // stop when the update twist's norm falls below this
  bool point_to_plane{};  // planar map voxels give point-to-plane residuals
  bool deskew{};          // when scans carry per-point times
  // Scale the constant-velocity prediction by the frame interval (irregular frames);
  // false repeats the last motion per frame.
  bool time_scaled_prediction{};
  bool recovery{};                 // try other starts when the alignment from the prediction fails
  double recovery_inlier_ratio{};  // below this share of points within a voxel of the map, it failed
  int threads{};                   // 0 = all cores

  // The given voxel, or where the derivation starts.
  double effectiveVoxelSize() const { return voxel_size > 0 ? voxel_size : max_range / 100.0; }

  // The documented defaults overridden by the keys present; an unknown key or a bad
  // value throws Error naming it.
  static LidarlocOdometryParams fromJson(const nlohmann::json& params);
  nlohmann::json toJson() const;
};

std::unique_ptr<Registration> createLidarlocOdometry(const nlohmann::json& params);
std::unique_ptr<Registration> createLidarlocOdometry(const LidarlocOdometryParams& params);

}  // namespace lidarloc
