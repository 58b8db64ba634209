#pragma once
// Rigid motion helpers for the odometry: the SE(3) exponential and logarithm
// (twist = translation part first, then rotation), and deskewing of sweeps under a
// constant body velocity.
#include <Eigen/Core>
#include <vector>

#include "pipeline/geometry/pose.h"

namespace lidarloc::odometry {

using Vector6d = Eigen::Matrix<double, 6, 1>;

Pose se3Exp(const Vector6d& twist);
Vector6d se3Log(const Pose& pose);

// Moves every point measured at time t (seconds, relative to the frame timestamp,
// sweep ending at the timestamp) to where it lies in the sensor frame at t = 0, for a
// sensor moving with constant body velocity (twist per second): p' = exp(t * v) p.
// The motion along the sweep is tabulated once and interpolated per point, which is
// exact to well below a millimetre for any physical velocity.
class SweepDeskewer {
 public:
  void deskew(const std::vector<Eigen::Vector3f>& points, const std::vector<float>& times, const Vector6d& velocity,
              std::vector<Eigen::Vector3f>& out);

 private:
  struct Affine {
    Eigen::Matrix3f rotation;
    Eigen::Vector3f translation;
  };
  std::vector<Affine> table_;
};

}  // namespace lidarloc::odometry
