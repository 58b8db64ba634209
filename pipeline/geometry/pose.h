#pragma once
// The one pose type of lidarloc: a rigid transform (SE3) on Eigen, right-handed,
// metres and radians. A pose P maps points of its local frame into the parent frame:
// p_parent = P * p_local.
//
// Euler angles follow the thesis' XYZ order: R = Rz(yaw) * Ry(pitch) * Rx(roll).
#include <Eigen/Geometry>
#include <string>
#include <string_view>
#include <vector>

namespace lidarloc {

using Pose = Eigen::Isometry3d;

struct RollPitchYaw {
  double roll = 0, pitch = 0, yaw = 0;  // radians
};

Pose makePose(const Eigen::Vector3d& translation, const RollPitchYaw& rpy);
Pose makePose(const Eigen::Vector3d& translation, const Eigen::Quaterniond& rotation);
Eigen::Matrix3d rotationFromRPY(const RollPitchYaw& rpy);
// Inverse of rotationFromRPY, pitch in [-pi/2, pi/2].
RollPitchYaw rpyFromRotation(const Eigen::Matrix3d& rotation);
// Unit quaternion with w >= 0 (one canonical sign for plots and files).
Eigen::Quaterniond quaternionOf(const Pose& pose);

// The pose a fraction s in [0, 1] of the way from a to b: translation linear,
// rotation by slerp (for poses sampled at other times than the scans).
Pose interpolatePose(const Pose& a, const Pose& b, double s);

// Wraps an angle to (-pi, pi].
double wrapAngle(double radians);
// Rotation angle of R in [0, pi].
double rotationAngle(const Eigen::Matrix3d& rotation);

// KITTI: 12 numbers, row-major 3x4 [R|t]. Parsing throws std::invalid_argument with
// a message that says what is wrong (wrong arity, not a number, not a rotation).
std::string toKittiLine(const Eigen::Matrix4d& matrix);
inline std::string toKittiLine(const Pose& pose) { return toKittiLine(pose.matrix()); }
// The line's 3x4 values as written, bottom row 0 0 0 1. The 3x3 part is checked to be
// near a rotation but not corrected: what the KITTI devkit computes its drift on.
Eigen::Matrix4d parseKittiMatrix(std::string_view line);
// The rigid pose of such a matrix: its 3x3 part replaced by the nearest rotation.
Pose rigidPoseOf(const Eigen::Matrix4d& matrix);
// parseKittiMatrix, then rigidPoseOf: for every use of the pose as a rigid motion.
Pose parseKittiLine(std::string_view line);
// The 4x4 matrices of rigid poses.
std::vector<Eigen::Matrix4d> matricesOf(const std::vector<Pose>& poses);

// TUM: "timestamp tx ty tz qx qy qz qw".
struct StampedPose {
  double timestamp = 0;
  Pose pose = Pose::Identity();
};
std::string toTumLine(double timestamp, const Pose& pose);
StampedPose parseTumLine(std::string_view line);

// Re-orthonormalises a nearly orthonormal rotation (text files carry ~6 digits).
Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m);

}  // namespace lidarloc
