#include "pipeline/recording/poses_io.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/common/text_lines.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

std::string formatCarla(const CarlaTransform& t) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g %.9g %.9g", t.x, t.y, t.z, t.roll, t.pitch, t.yaw);
  return buf;
}

CarlaTransform carlaFromNumbers(const std::vector<double>& v) {
  for (int i = 0; i < 3; ++i)
    if (std::abs(v[i]) > 1e9) throw std::invalid_argument("position beyond 1e9 m: not a vehicle pose");
  return {v[0], v[1], v[2], v[3], v[4], v[5]};
}

}  // namespace

std::vector<Eigen::Matrix4d> readKittiMatrices(const fs::path& path) {
  std::vector<Eigen::Matrix4d> matrices;
  forEachDataLine(path, kTableTextBytes, "pose file",
                  [&](const std::string& line, std::size_t) { matrices.push_back(parseKittiMatrix(line)); });
  if (matrices.empty()) throw InputError(path, "no poses in file");
  return matrices;
}

std::vector<Pose> rigidPosesOf(const std::vector<Eigen::Matrix4d>& matrices) {
  std::vector<Pose> poses;
  poses.reserve(matrices.size());
  for (const Eigen::Matrix4d& m : matrices) poses.push_back(rigidPoseOf(m));
  return poses;
}

std::vector<Pose> readKittiPoses(const fs::path& path) { return rigidPosesOf(readKittiMatrices(path)); }

std::vector<StampedPose> readTumPoses(const fs::path& path) {
  std::vector<StampedPose> poses;
  forEachDataLine(path, kTableTextBytes, "pose file", [&](const std::string& line, std::size_t) {
    poses.push_back(parseTumLine(line));
    if (poses.size() > 1 && poses.back().timestamp <= poses[poses.size() - 2].timestamp)
      throw std::invalid_argument("timestamps must increase");
  });
  if (poses.empty()) throw InputError(path, "no poses in file");
  return poses;
}

TrajectoryFormat detectTrajectoryFormat(const fs::path& path) {
  std::optional<TrajectoryFormat> format;
  forEachDataLine(path, kTableTextBytes, "pose file", [&](const std::string& line, std::size_t number) {
    if (format) return;  // the first data line decides
    std::istringstream ss(line);
    std::size_t count = 0;
    std::string token;
    while (ss >> token) ++count;
    if (count == 12) format = TrajectoryFormat::Kitti;
    if (count == 8) format = TrajectoryFormat::Tum;
    if (!format)
      throw InputError(path, number,
                       "not a trajectory line: expected 12 numbers (KITTI) or 8 (TUM), got " + std::to_string(count));
  });
  if (!format) throw InputError(path, "no poses in file");
  return *format;
}

std::vector<double> readTimes(const fs::path& path) {
  std::vector<double> times;
  forEachDataLine(path, kTableTextBytes, "times file", [&](const std::string& line, std::size_t) {
    times.push_back(parseNumbers(line, 1, "a time in seconds")[0]);
    if (times.size() > 1 && times.back() < times[times.size() - 2])
      throw std::invalid_argument("times must not decrease");
  });
  if (times.empty()) throw InputError(path, "no times in file");
  return times;
}

void writeKittiPoses(const fs::path& path, const std::vector<Pose>& poses) {
  writeKittiMatrices(path, matricesOf(poses));
}

void writeKittiMatrices(const fs::path& path, const std::vector<Eigen::Matrix4d>& matrices) {
  std::string text;
  for (const Eigen::Matrix4d& m : matrices) text += toKittiLine(m) + "\n";
  writeFileAtomically(path, text);
}

void writeTumPoses(const fs::path& path, const std::vector<StampedPose>& poses) {
  std::string text = "# timestamp tx ty tz qx qy qz qw\n";
  for (const StampedPose& p : poses) text += toTumLine(p.timestamp, p.pose) + "\n";
  writeFileAtomically(path, text);
}

CarlaActorTransform readCarlaActorTransform(const fs::path& path) {
  CarlaActorTransform result;
  std::size_t data_lines = 0;
  forEachDataLine(path, kSmallTextBytes, "CARLA transform file", [&](const std::string& line, std::size_t) {
    ++data_lines;
    if (data_lines == 1)
      result.timestamp = parseNumbers(line, 1, "line 1 is the timestamp in seconds")[0];
    else if (data_lines == 2)
      result.transform = carlaFromNumbers(parseNumbers(line, 6, "x y z roll pitch yaw"));
    else
      throw std::invalid_argument("unexpected extra line (expected timestamp, then x y z roll pitch yaw)");
  });
  if (data_lines < 2)
    throw InputError(path,
                     "expected 2 lines (timestamp, then x y z roll pitch yaw), got " + std::to_string(data_lines));
  return result;
}

void writeCarlaActorTransform(const fs::path& path, const CarlaActorTransform& t) {
  char stamp[64];
  std::snprintf(stamp, sizeof stamp, "%.9g", t.timestamp);
  writeFileAtomically(path, std::string(stamp) + "\n" + formatCarla(t.transform) + "\n");
}

CarlaTransform readCarlaRelativeTransform(const fs::path& path) {
  CarlaTransform result;
  std::size_t data_lines = 0;
  forEachDataLine(path, kSmallTextBytes, "CARLA transform file", [&](const std::string& line, std::size_t) {
    if (++data_lines > 1) throw std::invalid_argument("expected a single line x y z roll pitch yaw");
    result = carlaFromNumbers(parseNumbers(line, 6, "x y z roll pitch yaw"));
  });
  if (data_lines == 0) throw InputError(path, "empty: expected x y z roll pitch yaw");
  return result;
}

void writeCarlaRelativeTransform(const fs::path& path, const CarlaTransform& t) {
  writeFileAtomically(path, formatCarla(t) + "\n");
}

Eigen::Matrix4d readKittiCalibTr(const fs::path& path) {
  std::optional<Eigen::Matrix4d> tr;
  forEachDataLine(path, kSmallTextBytes, "calibration file", [&](const std::string& line, std::size_t) {
    if (line.rfind("Tr:", 0) == 0 || line.rfind("Tr_velo_cam:", 0) == 0 || line.rfind("Tr_velo_to_cam:", 0) == 0)
      tr = parseKittiMatrix(line.substr(line.find(':') + 1));
  });
  if (!tr) throw InputError(path, "no 'Tr:' line (velodyne to camera transform)");
  return *tr;
}

}  // namespace lidarloc
