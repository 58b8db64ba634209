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
  planes_.clear();
  changed_.clear();
  changed_list_.clear();
  refit_mark_.clear();
}

std::size_t LocalMap::pointCount() const { return std::accumulate(counts_.begin(), counts_.end(), std::size_t{0}); }

std::size_t LocalMap::memoryBytes() const {
  return index_.memoryBytes() + keys_.capacity() * sizeof(VoxelKey) + counts_.capacity() +
         points_.capacity() * sizeof(Eigen::Vector3f) + planes_.capacity() * sizeof(Eigen::Vector4f) +
         changed_.capacity() + (changed_list_.capacity() + refit_mark_.capacity() + refit_list_.capacity()) * 4;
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
      planes_.push_back(Eigen::Vector4f::Zero());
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
    if (!changed_[voxel]) {
      changed_[voxel] = 1;
      changed_list_.push_back(voxel);
    }
  }
  fitPlanes();
}

void LocalMap::fitPlanes() {
  // A voxel holds too few points, and too few scan lines, to show its surface (one
  // ring of a flat ground is a line), so planes are fitted to the points of the voxel
  // and its 26 neighbours. Every voxel whose neighbourhood changed is refitted.
  ++refit_stamp_;
  refit_mark_.resize(keys_.size(), 0);
  refit_list_.clear();
  for (const std::uint32_t voxel : changed_list_) {
    changed_[voxel] = 0;
    const Eigen::Vector3i c = unpackVoxel(keys_[voxel]);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const std::uint32_t n = index_.find(packVoxel(c.x() + dx, c.y() + dy, c.z() + dz));
          if (n == VoxelIndex::kAbsent || refit_mark_[n] == refit_stamp_) continue;
          refit_mark_[n] = refit_stamp_;
          refit_list_.push_back(n);
        }
  }
  changed_list_.clear();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, refit_list_.size(), 256), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::uint32_t voxel = refit_list_[i];
      Eigen::Vector4f& plane = planes_[voxel];
      plane.setZero();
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
            const Eigen::Vector3f* slots = &points_[static_cast<std::size_t>(n) * max_points_];
            for (int k = 0; k < counts_[n]; ++k) {
              const Eigen::Vector3d d = slots[k].cast<double>() - origin;
              sum += d;
              outer.noalias() += d * d.transpose();
            }
            count += counts_[n];
          }
      if (count < kMinPlanePoints) continue;
      const Eigen::Vector3d mean = sum / count;
      const Eigen::Matrix3d covariance = outer / count - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
      eigen.computeDirect(covariance);
      const Eigen::Vector3d& values = eigen.eigenvalues();  // ascending
      if (!(values(0) <= kMaxPlanarityRatio * values(1))) continue;
      const Eigen::Vector3d normal = eigen.eigenvectors().col(0).normalized();
      plane << normal.cast<float>(), static_cast<float>(-normal.dot(origin + mean));
    }
  });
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
    const auto last = static_cast<std::uint32_t>(keys_.size() - 1);
    if (voxel != last) {
      keys_[voxel] = keys_[last];
      counts_[voxel] = counts_[last];
      planes_[voxel] = planes_[last];
      std::copy_n(points_.begin() + static_cast<std::ptrdiff_t>(last) * max_points_, max_points_,
                  points_.begin() + static_cast<std::ptrdiff_t>(voxel) * max_points_);
      index_.assign(keys_[voxel], voxel);
    }
    keys_.pop_back();
    counts_.pop_back();
    planes_.pop_back();
    changed_.pop_back();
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
    for (int k = 0; k < count; ++k) {
      const float d2 = (slots[k] - q).squaredNorm();
      if (d2 < best) {
        best = d2;
        out.point = slots[k];
        out.voxel = voxel;
        found = true;
      }
    }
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
