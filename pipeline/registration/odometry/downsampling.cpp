#include "pipeline/registration/odometry/downsampling.h"

namespace lidarloc::odometry {

void ScanDownsampler::downsample(const PointCloud& scan, const Settings& settings, DownsampledScan& out) {
  const bool with_time = scan.hasTime();
  out.fine.clear();
  out.coarse.clear();
  out.fine_time.clear();
  out.coarse_time.clear();
  // Typical sweeps keep a third of their points at the fine resolution; the tables
  // grow on demand beyond that.
  fine_index_.clear(scan.size() / 3);
  coarse_index_.clear(scan.size() / 24);

  const float min2 = settings.min_range * settings.min_range;
  const float max2 = settings.max_range * settings.max_range;
  const float inverse_fine = 1.0f / settings.fine_voxel;
  const float inverse_coarse = 1.0f / settings.coarse_voxel;
  // Consecutive points of a sweep often share a voxel: skip the table for those.
  VoxelKey previous = ~VoxelKey{0};
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const Eigen::Vector3f& p = scan.points[i];
    const float r2 = p.squaredNorm();
    if (!(r2 >= min2 && r2 <= max2)) continue;
    const VoxelKey fine_key = keyOf(p, inverse_fine);
    if (fine_key == previous) continue;
    previous = fine_key;
    const auto fine_count = static_cast<std::uint32_t>(out.fine.size());
    if (fine_index_.findOrInsert(fine_key, fine_count) != VoxelIndex::kAbsent) continue;
    out.fine.push_back(p);
    if (with_time) out.fine_time.push_back(scan.time[i]);
    const auto coarse_count = static_cast<std::uint32_t>(out.coarse.size());
    if (coarse_index_.findOrInsert(keyOf(p, inverse_coarse), coarse_count) != VoxelIndex::kAbsent) continue;
    out.coarse.push_back(p);
    if (with_time) out.coarse_time.push_back(scan.time[i]);
  }
}

}  // namespace lidarloc::odometry
