#include "pipeline/registration/pcl_support.h"

#include <pcl/common/common.h>
#include <pcl/console/print.h>
#include <pcl/filters/voxel_grid.h>

#include <cstdint>
#include <cstdio>

namespace lidarloc::pcl_support {

Cloud::Ptr toPclCloud(const PointCloud& scan, double min_range, double max_range) {
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(scan.size());
  const float min_sq = static_cast<float>(min_range * min_range);
  const float max_sq = max_range > 0 ? static_cast<float>(max_range * max_range) : std::numeric_limits<float>::max();
  for (const Eigen::Vector3f& p : scan.points) {
    const float r_sq = p.squaredNorm();
    if (r_sq >= min_sq && r_sq <= max_sq) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  return cloud;
}

Cloud::Ptr voxelDownsample(const Cloud::ConstPtr& cloud, double leaf, const std::string& method) {
  if (leaf <= 0 || cloud->empty()) return Cloud::Ptr(new Cloud(*cloud));
  // The same bound PCL checks before falling back to the unfiltered input.
  pcl::PointXYZ min_p, max_p;
  pcl::getMinMax3D(*cloud, min_p, max_p);
  const float inverse = 1.0f / static_cast<float>(leaf);
  const std::int64_t dx = static_cast<std::int64_t>((max_p.x - min_p.x) * inverse) + 1;
  const std::int64_t dy = static_cast<std::int64_t>((max_p.y - min_p.y) * inverse) + 1;
  const std::int64_t dz = static_cast<std::int64_t>((max_p.z - min_p.z) * inverse) + 1;
  if (dx * dy * dz > static_cast<std::int64_t>(std::numeric_limits<std::int32_t>::max())) {
    char message[256];
    std::snprintf(message, sizeof message,
                  "%s: voxel leaf %g m is too small for a scan spanning %.0f x %.0f x %.0f m (PCL's VoxelGrid "
                  "indices would overflow); use a larger leaf or limit max_range",
                  method.c_str(), leaf, max_p.x - min_p.x, max_p.y - min_p.y, max_p.z - min_p.z);
    throw Error(message);
  }
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  grid.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(leaf));
  Cloud::Ptr filtered(new Cloud);
  grid.filter(*filtered);
  return filtered;
}

void quietPclConsole() { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }

Pose poseFromMatrix(const Eigen::Matrix4f& matrix) {
  const Eigen::Matrix4d m = matrix.cast<double>();
  Pose pose = Pose::Identity();
  pose.translation() = m.topRightCorner<3, 1>();
  // PCL works in float: re-orthonormalise so that chained poses stay rigid. A
  // non-finite result is passed on as is for the runner to reject.
  pose.linear() = m.allFinite() ? nearestRotation(m.topLeftCorner<3, 3>()) : Eigen::Matrix3d(m.topLeftCorner<3, 3>());
  return pose;
}

Eigen::Matrix4f matrixFromPose(const Pose& pose) { return pose.matrix().cast<float>(); }

}  // namespace lidarloc::pcl_support
