#pragma once
// One LIDAR scan in lidarloc's right-handed sensor frame (x forward, y left, z up).
#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace lidarloc {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;  // same length as points (0 where the file has none)
  // Per-point acquisition time in seconds relative to the frame's timestamp (the
  // simulator's sweeps end at the timestamp, so their times lie in [-period, 0]).
  // Empty when the scan carries no per-point time.
  std::vector<float> time;

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool hasTime() const { return !time.empty(); }
  void reserve(std::size_t n, bool with_time) {
    points.reserve(n);
    intensity.reserve(n);
    if (with_time) time.reserve(n);
  }
};

}  // namespace lidarloc
