#pragma once
// CARLA / Unreal conventions, made explicit.
//
// CARLA's world is left-handed: x forward, y right, z up, metres; a Rotation is
// (pitch, yaw, roll) in degrees, and CARLA builds its matrix so that the forward axis
// is (cos p cos y, cos p sin y, sin p): positive pitch is nose up, positive yaw turns
// right. lidarloc's frame is right-handed (x forward, y left, z up): we mirror y.
// With S = diag(1, -1, 1), a CARLA transform (M, t) becomes (S M S, S t), and a point p
// in any CARLA frame becomes S p. The same S applies to poses, the sensor mount and
// points, so the geometry is preserved exactly.
//
// Working the conjugation through CARLA's matrix, M = Rz(yaw) Ry(-pitch) Rx(-roll),
// so S M S = Rz(-yaw) Ry(-pitch) Rx(roll): in lidarloc's RPY,
//   roll = +roll_carla, pitch = -pitch_carla, yaw = -yaw_carla (radians).
#include <Eigen/Core>

#include "pipeline/geometry/pose.h"

namespace lidarloc {

struct CarlaTransform {
  double x = 0, y = 0, z = 0;           // metres, CARLA world (left-handed)
  double roll = 0, pitch = 0, yaw = 0;  // degrees
};

// The rotation matrix CARLA builds for Rotation(pitch, yaw, roll), left-handed.
Eigen::Matrix3d carlaRotationMatrix(double pitch_deg, double yaw_deg, double roll_deg);

// CARLA (left-handed, degrees) <-> lidarloc pose (right-handed, radians).
Pose poseFromCarla(const CarlaTransform& carla);
CarlaTransform carlaFromPose(const Pose& pose);

// Mirrors y: a point (or vector) between CARLA's frame and ours; its own inverse.
inline Eigen::Vector3d mirrorY(const Eigen::Vector3d& v) { return {v.x(), -v.y(), v.z()}; }
inline Eigen::Vector3f mirrorY(const Eigen::Vector3f& v) { return {v.x(), -v.y(), v.z()}; }

}  // namespace lidarloc
