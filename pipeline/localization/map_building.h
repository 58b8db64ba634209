#pragma once
// Building prior maps (prior_map.h): a survey of a simulated town's static world, or
// the scans of a recording accumulated at known poses with moving objects removed.
#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/simulation/town.h"

namespace lidarloc {

struct SurveyMapOptions {
  double resolution = 0.5;  // [m]
  // [m] above the road surface: surfaces higher up (tower walls, roofs) are left out,
  // as a mobile mapping survey from the streets would not see them either.
  double max_height = 25.0;
};

// The town's static world (ground, buildings, poles, trees, parked cars; no traffic)
// as a mobile mapping survey sees it: a 360-degree scanner driven along both
// directions of every road marks the triangles it sees, and those are sampled densely
// and voxelized (surfaces hidden from every street, such as the ground under
// buildings or closed courtyards, are left out). In the simulator's world frame: the
// frame of a simulated recording's ground truth.
PriorMap surveyMap(const sim::Town& town, const SurveyMapOptions& options);

// The survey scanner: its positions (every few metres along the outer lane of both
// directions of every road, 2 m above it), its range and its elevation band (above
// and below the horizon; it covers what the vehicles' LIDARs see).
std::vector<Eigen::Vector3f> surveyPositions(const sim::Town& town);
inline constexpr double kSurveyRange = 120.0;        // [m]
inline constexpr double kSurveyElevationDeg = 30.0;  // [deg]

struct RecordingMapOptions {
  double resolution = 0.5;  // [m]
  double min_range = 2.5;   // [m] closer points are the vehicle itself
  double max_range = 80.0;  // [m] farther points are too sparse and noisy for a map
  bool remove_moving = true;
};

struct RecordingMapStats {
  std::size_t frames = 0;          // frames accumulated
  std::size_t points = 0;          // points accumulated
  std::size_t voxels = 0;          // occupied voxels before removal
  std::size_t removed_voxels = 0;  // seen through more often than seen
};

// The sensor's velocity at frame i (body twist per second), from the poses beside it
// (one entry per frame of the recording): what a timed scan is deskewed with.
std::optional<odometry::Vector6d> velocityAt(const Recording& recording, const std::vector<std::optional<Pose>>& poses,
                                             std::size_t i);

// Accumulates every frame that has a pose (sensor pose in the recording's world
// frame, one entry per frame of the recording) into voxel centroids. Timed scans are
// deskewed with the velocity between neighbouring poses.
//
// Moving objects: a second pass casts each scan's rays (one per voxel of twice the
// map resolution) through the map. An occupied voxel is "seen through" by a scan
// when a ray of it passes within half a voxel of the voxel's centroid before the last
// 10 % of the ray (grazing rays near their end would otherwise erase the ground). A
// voxel seen through by at least two scans and by more scans than hit it is removed:
// a car that drove on is seen through once it has gone; a parked car is hit every
// time. (A car that waited beside the vehicle for most of the drive stays.)
PriorMap mapFromRecording(const Recording& recording, const std::vector<std::optional<Pose>>& poses,
                          const RecordingMapOptions& options, RecordingMapStats* stats = nullptr);

}  // namespace lidarloc
