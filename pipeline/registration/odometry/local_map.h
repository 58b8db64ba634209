#pragma once
// The local map of the odometry: points in a voxel hash (at most max_points per voxel,
// spaced at least voxel / sqrt(max_points) apart), cropped to a radius around the
// sensor, with a plane fitted to every voxel for point-to-plane residuals.
//
// Storage is flat: voxel i owns slots [i * max_points, (i + 1) * max_points) of one
// point array, so a lookup touches the hash slot and one contiguous block; removing
// a voxel moves the last voxel into its place. Each voxel also keeps the sums of its
// points' offsets from its first point and of their outer products, so that a plane
// fit over 27 voxels adds 27 sums instead of every point again.
//
// Planes are fitted when first asked for after their neighbourhood changed: a scan
// changes thousands of voxels, of which an alignment looks at a few hundred.
#include <Eigen/Core>
#include <atomic>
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

  // Adds points given in the map frame; the planes around changed voxels become stale.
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

  // Plane of a voxel as (unit normal, offset): n . x + offset = 0, fitted to the points
  // of the voxel and its 26 neighbours. The normal is zero where they are too few or not
  // planar. Safe to call from several threads while the map is not changed.
  Eigen::Vector4f plane(std::uint32_t voxel) const;

 private:
  void markPlanesStale();
  // Marks the planes of the voxel with this key and of its neighbours as stale.
  void markNeighbourPlanesStale(VoxelKey key);
  Eigen::Vector4f fitPlane(std::uint32_t voxel) const;

  // A voxel's plane is stale, being stored by one of the threads that fitted it, or
  // stored. Copyable so that it can live in a vector that is resized while no thread
  // reads it.
  enum PlaneState : std::uint8_t { kStale, kStoring, kStored };
  struct AtomicPlaneState {
    std::atomic<std::uint8_t> value{kStale};
    AtomicPlaneState() = default;
    AtomicPlaneState(const AtomicPlaneState& other) : value(other.value.load(std::memory_order_relaxed)) {}
    AtomicPlaneState& operator=(const AtomicPlaneState& other) {
      value.store(other.value.load(std::memory_order_relaxed), std::memory_order_relaxed);
      return *this;
    }
  };

  struct Moments {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();    // of (point - first point)
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();  // of their outer products
  };

  float voxel_size_;
  float inverse_voxel_size_;
  int max_points_;
  float min_spacing2_;
  VoxelIndex index_;                     // voxel key -> voxel number
  std::vector<VoxelKey> keys_;           // per voxel
  std::vector<std::uint8_t> counts_;     // per voxel
  std::vector<Eigen::Vector3f> points_;  // max_points_ slots per voxel
  std::vector<Moments> moments_;         // per voxel
  std::vector<std::uint8_t> changed_;    // per voxel: points added by this add()
  std::vector<std::uint32_t> changed_list_;
  // Per voxel, a cache that plane() fills.
  mutable std::vector<Eigen::Vector4f> planes_;
  mutable std::vector<AtomicPlaneState> plane_states_;
};

}  // namespace lidarloc::odometry
