#pragma once
// The local map of the odometry: points in a voxel hash (at most max_points per voxel,
// spaced at least voxel / sqrt(max_points) apart), cropped to a radius around the
// sensor, with a plane fitted to every voxel for point-to-plane residuals.
//
// Storage is flat: voxel i owns slots [i * max_points, (i + 1) * max_points) of one
// point array, so a lookup touches the hash slot and one contiguous block; removing
// a voxel moves the last voxel into its place.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/registration/odometry/voxel_index.h"

namespace lidarloc::odometry {

class LocalMap {
 public:
  LocalMap(float voxel_size, int max_points_per_voxel);

  void clear();
  bool empty() const { return keys_.empty(); }
  std::size_t voxelCount() const { return keys_.size(); }
  std::size_t pointCount() const;
  // Bytes held by the map's arrays.
  std::size_t memoryBytes() const;

  // Adds points given in the map frame, then refits the planes of changed voxels.
  void add(const std::vector<Eigen::Vector3f>& points);
  // Drops the voxels whose first point lies farther than max_distance from origin.
  void removeFarFrom(const Eigen::Vector3f& origin, float max_distance);

  struct Neighbor {
    Eigen::Vector3f point;
    float distance2 = 0;
    std::uint32_t voxel = 0;
  };
  // The map point nearest to q within max_distance, searched in q's voxel and the 26
  // around it (so exact up to one voxel size). False when there is none.
  bool nearest(const Eigen::Vector3f& q, float max_distance, Neighbor& out) const;

  // Plane of a voxel as (unit normal, offset): n . x + offset = 0. The normal is zero
  // where the voxel's points are too few or not planar.
  const Eigen::Vector4f& plane(std::uint32_t voxel) const { return planes_[voxel]; }

 private:
  void fitPlanes();

  float voxel_size_;
  float inverse_voxel_size_;
  int max_points_;
  float min_spacing2_;
  VoxelIndex index_;                     // voxel key -> voxel number
  std::vector<VoxelKey> keys_;           // per voxel
  std::vector<std::uint8_t> counts_;     // per voxel
  std::vector<Eigen::Vector3f> points_;  // max_points_ slots per voxel
  std::vector<Eigen::Vector4f> planes_;  // per voxel
  std::vector<std::uint8_t> changed_;    // per voxel: points added since the last plane fit
  std::vector<std::uint32_t> changed_list_;
  std::vector<std::uint32_t> refit_mark_;  // per voxel: stamp of the last refit
  std::vector<std::uint32_t> refit_list_;
  std::uint32_t refit_stamp_ = 0;
};

}  // namespace lidarloc::odometry
