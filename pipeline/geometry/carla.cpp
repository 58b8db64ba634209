#include "pipeline/geometry/carla.h"
#include "pipeline/geometry/angles.h"

#include <algorithm>
#include <cmath>

namespace lidarloc {
namespace {

Eigen::Matrix3d mirror() { return Eigen::Vector3d(1, -1, 1).asDiagonal(); }
}  // namespace

Eigen::Matrix3d carlaRotationMatrix(double pitch_deg, double yaw_deg, double roll_deg) {
  const double cp = std::cos(pitch_deg * kRadiansPerDegree), sp = std::sin(pitch_deg * kRadiansPerDegree);
  const double cy = std::cos(yaw_deg * kRadiansPerDegree), sy = std::sin(yaw_deg * kRadiansPerDegree);
  const double cr = std::cos(roll_deg * kRadiansPerDegree), sr = std::sin(roll_deg * kRadiansPerDegree);
  Eigen::Matrix3d m;
  m << cp * cy, cy * sp * sr - sy * cr, -cy * sp * cr - sy * sr,  //
      cp * sy, sy * sp * sr + cy * cr, -sy * sp * cr + cy * sr,   //
      sp, -cp * sr, cp * cr;
  return m;
}

Pose poseFromCarla(const CarlaTransform& c) {
  const Eigen::Matrix3d s = mirror();
  Pose p = Pose::Identity();
  p.linear() = s * carlaRotationMatrix(c.pitch, c.yaw, c.roll) * s;
  p.translation() = mirrorY(Eigen::Vector3d(c.x, c.y, c.z));
  return p;
}

CarlaTransform carlaFromPose(const Pose& pose) {
  const Eigen::Matrix3d s = mirror();
  const Eigen::Matrix3d m = s * pose.linear() * s;
  const Eigen::Vector3d t = mirrorY(Eigen::Vector3d(pose.translation()));
  CarlaTransform c;
  c.x = t.x();
  c.y = t.y();
  c.z = t.z();
  c.pitch = std::asin(std::clamp(m(2, 0), -1.0, 1.0)) * kDegreesPerRadian;
  c.yaw = std::atan2(m(1, 0), m(0, 0)) * kDegreesPerRadian;
  c.roll = std::atan2(-m(2, 1), m(2, 2)) * kDegreesPerRadian;
  return c;
}

}  // namespace lidarloc
