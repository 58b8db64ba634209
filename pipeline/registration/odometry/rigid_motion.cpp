#include "pipeline/registration/odometry/rigid_motion.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace lidarloc::odometry {
namespace {

Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

}  // namespace

Pose se3Exp(const Vector6d& twist) {
  const Eigen::Vector3d v = twist.head<3>();
  const Eigen::Vector3d w = twist.tail<3>();
  const double theta2 = w.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d W = hat(w);
  // Coefficients of Rodrigues' formula and of the left Jacobian V, with Taylor
  // expansions near zero where the closed forms lose precision.
  double a, b, c;
  if (theta < 1e-5) {
    a = 1 - theta2 / 6;
    b = 0.5 - theta2 / 24;
    c = 1.0 / 6 - theta2 / 120;
  } else {
    a = std::sin(theta) / theta;
    b = (1 - std::cos(theta)) / theta2;
    c = (theta - std::sin(theta)) / (theta2 * theta);
  }
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::Matrix3d::Identity() + a * W + b * W * W;
  pose.translation() = (Eigen::Matrix3d::Identity() + b * W + c * W * W) * v;
  return pose;
}

Vector6d se3Log(const Pose& pose) {
  const Eigen::AngleAxisd angle_axis(pose.linear());
  const double theta = angle_axis.angle();
  const Eigen::Vector3d w = theta * angle_axis.axis();
  const Eigen::Matrix3d W = hat(w);
  // Inverse of the left Jacobian: I - W/2 + k W^2.
  const double theta2 = theta * theta;
  const double k =
      theta < 1e-5 ? 1.0 / 12 + theta2 / 720 : (1 - theta * std::sin(theta) / (2 * (1 - std::cos(theta)))) / theta2;
  Vector6d twist;
  twist.head<3>() = (Eigen::Matrix3d::Identity() - 0.5 * W + k * W * W) * pose.translation();
  twist.tail<3>() = w;
  return twist;
}

void SweepDeskewer::deskew(const std::vector<Eigen::Vector3f>& points, const std::vector<float>& times,
                           const Vector6d& velocity, std::vector<Eigen::Vector3f>& out) {
  out.resize(points.size());
  if (points.empty()) return;
  const auto [min_it, max_it] = std::minmax_element(times.begin(), times.end());
  const float t0 = *min_it;
  const float span = *max_it - t0;
  constexpr int kSteps = 256;
  table_.resize(kSteps + 1);
  for (int i = 0; i <= kSteps; ++i) {
    const Pose m = se3Exp(velocity * (t0 + span * i / kSteps));
    table_[i] = {m.linear().cast<float>(), m.translation().cast<float>()};
  }
  const float steps_per_second = span > 0 ? kSteps / span : 0.0f;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 4096), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const float u = std::clamp((times[i] - t0) * steps_per_second, 0.0f, static_cast<float>(kSteps));
      const int lo = std::min(static_cast<int>(u), kSteps - 1);
      const float f = u - lo;
      // Blending neighbouring table entries: the rotation error of the blend is of
      // the order of (angle per step)^2, far below measurement noise.
      const Affine& a = table_[lo];
      const Affine& b = table_[lo + 1];
      const Eigen::Vector3f pa = a.rotation * points[i] + a.translation;
      const Eigen::Vector3f pb = b.rotation * points[i] + b.translation;
      out[i] = pa + f * (pb - pa);
    }
  });
}

}  // namespace lidarloc::odometry
