#include "pipeline/geometry/pose.h"

#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "pipeline/common/text_lines.h"

namespace lidarloc {
namespace {

void checkRotation(const Eigen::Matrix3d& r) {
  const double orthogonality = (r * r.transpose() - Eigen::Matrix3d::Identity()).norm();
  if (orthogonality > 1e-2 || r.determinant() < 0) throw std::invalid_argument("the 3x3 part is not a rotation matrix");
}

std::string formatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

Eigen::Matrix3d rotationFromRPY(const RollPitchYaw& rpy) {
  return (Eigen::AngleAxisd(rpy.yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

RollPitchYaw rpyFromRotation(const Eigen::Matrix3d& r) {
  RollPitchYaw rpy;
  rpy.pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  if (std::abs(r(2, 0)) < 1.0 - 1e-12) {
    rpy.roll = std::atan2(r(2, 1), r(2, 2));
    rpy.yaw = std::atan2(r(1, 0), r(0, 0));
  } else {
    // Gimbal lock: only yaw - roll (or yaw + roll) is defined; put it all in yaw.
    rpy.roll = 0;
    rpy.yaw = std::atan2(-r(0, 1), r(1, 1));
  }
  return rpy;
}

Pose makePose(const Eigen::Vector3d& translation, const RollPitchYaw& rpy) {
  Pose p = Pose::Identity();
  p.linear() = rotationFromRPY(rpy);
  p.translation() = translation;
  return p;
}

Pose makePose(const Eigen::Vector3d& translation, const Eigen::Quaterniond& rotation) {
  Pose p = Pose::Identity();
  p.linear() = rotation.normalized().toRotationMatrix();
  p.translation() = translation;
  return p;
}

Eigen::Quaterniond quaternionOf(const Pose& pose) {
  Eigen::Quaterniond q(pose.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

Pose interpolatePose(const Pose& a, const Pose& b, double s) {
  const Eigen::Quaterniond qa(a.rotation()), qb(b.rotation());
  return makePose((1 - s) * a.translation() + s * b.translation(), qa.slerp(s, qb));
}

double wrapAngle(double a) {
  a = std::fmod(a, 2 * M_PI);
  if (a <= -M_PI) a += 2 * M_PI;
  if (a > M_PI) a -= 2 * M_PI;
  return a;
}

double rotationAngle(const Eigen::Matrix3d& r) {
  const double c = std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c);
}

Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1;
    r = u * svd.matrixV().transpose();
  }
  return r;
}

std::string toKittiLine(const Eigen::Matrix4d& m) {
  std::string line;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      if (!line.empty()) line += ' ';
      line += formatNumber(m(r, c));
    }
  return line;
}

namespace {
// Positions beyond this are no vehicle's (UTM coordinates are below 1e7 m); larger
// values would make the squared errors of the metrics overflow to infinity.
constexpr double kMaxPositionMetres = 1e9;

void checkPosition(const Eigen::Vector3d& t) {
  if (!(t.array().abs() <= kMaxPositionMetres).all())
    throw std::invalid_argument("position beyond 1e9 m (" + std::to_string(t.cwiseAbs().maxCoeff()) +
                                "): not a vehicle pose, and it would make the metrics infinite");
}
}  // namespace

Eigen::Matrix4d parseKittiMatrix(std::string_view line) {
  const std::vector<double> v = parseNumbers(line);
  if (v.size() != 12)
    throw std::invalid_argument("expected 12 numbers (row-major 3x4 [R|t]), got " + std::to_string(v.size()));
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
  checkRotation(m.topLeftCorner<3, 3>());
  checkPosition(m.topRightCorner<3, 1>());
  return m;
}

Pose rigidPoseOf(const Eigen::Matrix4d& matrix) {
  Pose p = Pose::Identity();
  p.linear() = nearestRotation(matrix.topLeftCorner<3, 3>());
  p.translation() = matrix.topRightCorner<3, 1>();
  return p;
}

Pose parseKittiLine(std::string_view line) { return rigidPoseOf(parseKittiMatrix(line)); }

std::vector<Eigen::Matrix4d> matricesOf(const std::vector<Pose>& poses) {
  std::vector<Eigen::Matrix4d> matrices;
  matrices.reserve(poses.size());
  for (const Pose& p : poses) matrices.push_back(p.matrix());
  return matrices;
}

std::string toTumLine(double timestamp, const Pose& pose) {
  const Eigen::Quaterniond q = quaternionOf(pose);
  const Eigen::Vector3d t = pose.translation();
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g", timestamp, t.x(), t.y(), t.z(), q.x(),
                q.y(), q.z(), q.w());
  return buf;
}

StampedPose parseTumLine(std::string_view line) {
  const std::vector<double> v = parseNumbers(line);
  if (v.size() != 8)
    throw std::invalid_argument("expected 8 numbers (timestamp tx ty tz qx qy qz qw), got " + std::to_string(v.size()));
  const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
  if (std::abs(q.norm() - 1.0) > 1e-2) throw std::invalid_argument("quaternion is not of unit length");
  const Eigen::Vector3d t(v[1], v[2], v[3]);
  checkPosition(t);
  return {v[0], makePose(t, q)};
}

}  // namespace lidarloc
