#include "pipeline/registration/odometry/local_map.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace lidarloc::odometry {
namespace {

// A voxel's points form a plane when the spread across it is small against the spread
// along it (smallest eigenvalue of their covariance against the middle one).
constexpr int kMinPlanePoints = 5;
constexpr double kMaxPlanarityRatio = 0.05;

}  // namespace

LocalMap::LocalMap(float voxel_size, int max_points_per_voxel)
    : voxel_size_(voxel_size),
      inverse_voxel_size_(1.0f / voxel_size),
      max_points_(max_points_per_voxel),
      min_spacing2_(voxel_size * voxel_size / static_cast<float>(max_points_per_voxel)) {}

void LocalMap::clear() {
  index_.clear();
  keys_.clear();
  counts_.clear();
  points_.clear();
  moments_.clear();
  changed_.clear();
  changed_list_.clear();
  planes_.clear();
  plane_states_.clear();
}

std::size_t LocalMap::pointCount() const { return std::accumulate(counts_.begin(), counts_.end(), std::size_t{0}); }

std::size_t LocalMap::memoryBytes() const {
  return index_.memoryBytes() + keys_.capacity() * sizeof(VoxelKey) + counts_.capacity() +
         points_.capacity() * sizeof(Eigen::Vector3f) + planes_.capacity() * sizeof(Eigen::Vector4f) +
         moments_.capacity() * sizeof(Moments) + changed_.capacity() + changed_list_.capacity() * 4 +
         plane_states_.capacity() * sizeof(AtomicPlaneState);
}

void LocalMap::add(const std::vector<Eigen::Vector3f>& points) {
  for (const Eigen::Vector3f& p : points) {
    const VoxelKey key = keyOf(p, inverse_voxel_size_);
    const auto next = static_cast<std::uint32_t>(keys_.size());
    std::uint32_t voxel = index_.findOrInsert(key, next);
    if (voxel == VoxelIndex::kAbsent) {
      voxel = next;
      keys_.push_back(key);
      counts_.push_back(0);
      moments_.emplace_back();
      planes_.emplace_back();
      plane_states_.emplace_back();
      changed_.push_back(0);
      points_.resize(points_.size() + max_points_);
    }
    std::uint8_t& count = counts_[voxel];
    if (count == max_points_) continue;
    const Eigen::Vector3f* slots = &points_[static_cast<std::size_t>(voxel) * max_points_];
    bool crowded = false;
    for (int k = 0; k < count && !crowded; ++k) crowded = (slots[k] - p).squaredNorm() < min_spacing2_;
    if (crowded) continue;
    points_[static_cast<std::size_t>(voxel) * max_points_ + count] = p;
    ++count;
    const Eigen::Vector3d offset = p.cast<double>() - slots[0].cast<double>();
    moments_[voxel].sum += offset;
    moments_[voxel].outer.noalias() += offset * offset.transpose();
    if (!changed_[voxel]) {
      changed_[voxel] = 1;
      changed_list_.push_back(voxel);
    }
  }
  markPlanesStale();
}

void LocalMap::markPlanesStale() {
  // A voxel holds too few points, and too few scan lines, to show its surface (one
  // ring of a flat ground is a line), so planes are fitted to the points of the voxel
  // and its 26 neighbours: every voxel next to a changed (or removed) one needs a new fit.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, changed_list_.size(), 512), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::uint32_t voxel = changed_list_[i];
      changed_[voxel] = 0;
      markNeighbourPlanesStale(keys_[voxel]);
    }
  });
  changed_list_.clear();
}

void LocalMap::markNeighbourPlanesStale(VoxelKey key) {
  const Eigen::Vector3i c = unpackVoxel(key);
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const std::uint32_t n = index_.find(packVoxel(c.x() + dx, c.y() + dy, c.z() + dz));
        if (n != VoxelIndex::kAbsent) plane_states_[n].value.store(kStale, std::memory_order_relaxed);
      }
}

Eigen::Vector4f LocalMap::plane(std::uint32_t voxel) const {
  std::atomic<std::uint8_t>& state = plane_states_[voxel].value;
  if (state.load(std::memory_order_acquire) == kStored) return planes_[voxel];
  // Threads that meet the same stale plane each fit it (the fit depends on the map
  // alone, so they agree); the first to claim it stores it.
  const Eigen::Vector4f plane = fitPlane(voxel);
  std::uint8_t expected = kStale;
  if (state.compare_exchange_strong(expected, kStoring, std::memory_order_acquire)) {
    planes_[voxel] = plane;
    state.store(kStored, std::memory_order_release);
  }
  return plane;
}

Eigen::Vector4f LocalMap::fitPlane(std::uint32_t voxel) const {
  // Centred on the voxel's first point so that far-away coordinates keep their precision.
  const Eigen::Vector3d origin = points_[static_cast<std::size_t>(voxel) * max_points_].cast<double>();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  int count = 0;
  const Eigen::Vector3i c = unpackVoxel(keys_[voxel]);
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const std::uint32_t n = index_.find(packVoxel(c.x() + dx, c.y() + dy, c.z() + dz));
        if (n == VoxelIndex::kAbsent) continue;
        // Moments about the neighbour's first point, moved to this voxel's origin.
        const Moments& m = moments_[n];
        const double points = counts_[n];
        const Eigen::Vector3d shift = points_[static_cast<std::size_t>(n) * max_points_].cast<double>() - origin;
        const Eigen::Vector3d shifted_sum = m.sum + points * shift;
        sum += shifted_sum;
        outer.noalias() += m.outer + shift * m.sum.transpose() + shifted_sum * shift.transpose();
        count += counts_[n];
      }
  if (count < kMinPlanePoints) return Eigen::Vector4f::Zero();
  const Eigen::Vector3d mean = sum / count;
  const Eigen::Matrix3d covariance = outer / count - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(covariance);
  const Eigen::Vector3d& values = eigen.eigenvalues();  // ascending
  if (!(values(0) <= kMaxPlanarityRatio * values(1))) return Eigen::Vector4f::Zero();
  const Eigen::Vector3d normal = eigen.eigenvectors().col(0).normalized();
  Eigen::Vector4f plane;
  plane << normal.cast<float>(), static_cast<float>(-normal.dot(origin + mean));
  return plane;
}

void LocalMap::removeFarFrom(const Eigen::Vector3f& origin, float max_distance) {
  const float max2 = max_distance * max_distance;
  std::uint32_t voxel = 0;
  while (voxel < keys_.size()) {
    const Eigen::Vector3f& first = points_[static_cast<std::size_t>(voxel) * max_points_];
    if ((first - origin).squaredNorm() <= max2) {
      ++voxel;
      continue;
    }
    index_.erase(keys_[voxel]);
    markNeighbourPlanesStale(keys_[voxel]);
    const auto last = static_cast<std::uint32_t>(keys_.size() - 1);
    if (voxel != last) {
      keys_[voxel] = keys_[last];
      counts_[voxel] = counts_[last];
      moments_[voxel] = moments_[last];
      planes_[voxel] = planes_[last];
      plane_states_[voxel] = plane_states_[last];
      std::copy_n(points_.begin() + static_cast<std::ptrdiff_t>(last) * max_points_, max_points_,
                  points_.begin() + static_cast<std::ptrdiff_t>(voxel) * max_points_);
      index_.assign(keys_[voxel], voxel);
    }
    keys_.pop_back();
    counts_.pop_back();
    moments_.pop_back();
    changed_.pop_back();
    planes_.pop_back();
    plane_states_.pop_back();
    points_.resize(points_.size() - max_points_);
  }
}

bool LocalMap::nearest(const Eigen::Vector3f& q, float max_distance, Neighbor& out) const {
  float best = max_distance * max_distance;
  bool found = false;
  const Eigen::Vector3i centre = voxelOf(q, inverse_voxel_size_);
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(centre[a] - 1, floorToInt((q[a] - max_distance) * inverse_voxel_size_));
    hi[a] = std::min(centre[a] + 1, floorToInt((q[a] + max_distance) * inverse_voxel_size_));
  }
  auto scan = [&](int x, int y, int z) {
    const std::uint32_t voxel = index_.find(packVoxel(x, y, z));
    if (voxel == VoxelIndex::kAbsent) return;
    const Eigen::Vector3f* slots = &points_[static_cast<std::size_t>(voxel) * max_points_];
    const int count = counts_[voxel];
    int nearest_slot = -1;
    for (int k = 0; k < count; ++k) {
      const float d2 = (slots[k] - q).squaredNorm();
      if (d2 < best) {
        best = d2;
        nearest_slot = k;
      }
    }
    if (nearest_slot < 0) return;
    out.point = slots[nearest_slot];
    out.voxel = voxel;
    found = true;
  };
  // The query's own voxel first: it usually holds the answer, which then prunes the
  // neighbours by their box distance.
  scan(centre.x(), centre.y(), centre.z());
  for (int x = lo[0]; x <= hi[0]; ++x) {
    const float dx = std::max({x * voxel_size_ - q.x(), 0.0f, q.x() - (x + 1) * voxel_size_});
    for (int y = lo[1]; y <= hi[1]; ++y) {
      const float dy = std::max({y * voxel_size_ - q.y(), 0.0f, q.y() - (y + 1) * voxel_size_});
      const float dxy2 = dx * dx + dy * dy;
      if (dxy2 >= best) continue;
      for (int z = lo[2]; z <= hi[2]; ++z) {
        if (x == centre.x() && y == centre.y() && z == centre.z()) continue;
        const float dz = std::max({z * voxel_size_ - q.z(), 0.0f, q.z() - (z + 1) * voxel_size_});
        if (dxy2 + dz * dz >= best) continue;
        scan(x, y, z);
      }
    }
  }
  out.distance2 = best;
  return found;
}

}  // namespace lidarloc::odometry
