#pragma once
// Range cropping and voxel downsampling of a scan at two resolutions in one pass:
// the fine set feeds the local map, the coarse set is the registration source.
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "pipeline/recording/point_cloud.h"
#include "pipeline/registration/odometry/voxel_index.h"

namespace lidarloc::odometry {

struct DownsampledScan {
  std::vector<Eigen::Vector3f> fine, coarse;
  std::vector<float> fine_time, coarse_time;  // per-point times, empty when the scan has none
};

class ScanDownsampler {
 public:
  struct Settings {
    float min_range = 0;
    float max_range = 100;
    float fine_voxel = 0.5f;
    float coarse_voxel = 1.5f;
  };

  // Keeps the first point of every occupied voxel, at both resolutions; the coarse set
  // is the coarse voxelization of the fine one. Non-finite points fail the range test
  // and are dropped. Reuses its buffers from call to call.
  void downsample(const PointCloud& scan, const Settings& settings, DownsampledScan& out);

 private:
  VoxelIndex fine_index_, coarse_index_;
};

}  // namespace lidarloc::odometry
