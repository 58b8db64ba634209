#pragma once
// Pose, time and transform files. Every parser throws InputError with file and line.
#include <filesystem>
#include <vector>

#include "pipeline/geometry/carla.h"
#include "pipeline/geometry/pose.h"

namespace lidarloc {

// The file's 3x4 values as written (rotations not corrected, as the KITTI devkit reads them).
std::vector<Eigen::Matrix4d> readKittiMatrices(const std::filesystem::path& path);
// Each matrix's nearest rigid pose (rigidPoseOf).
std::vector<Pose> rigidPosesOf(const std::vector<Eigen::Matrix4d>& matrices);
// readKittiMatrices, then rigidPosesOf.
std::vector<Pose> readKittiPoses(const std::filesystem::path& path);
std::vector<StampedPose> readTumPoses(const std::filesystem::path& path);
// Detects KITTI (12 numbers a line) or TUM (8) from the first data line.
enum class TrajectoryFormat { Kitti, Tum };
TrajectoryFormat detectTrajectoryFormat(const std::filesystem::path& path);
// One number per line.
std::vector<double> readTimes(const std::filesystem::path& path);

void writeKittiPoses(const std::filesystem::path& path, const std::vector<Pose>& poses);
void writeKittiMatrices(const std::filesystem::path& path, const std::vector<Eigen::Matrix4d>& matrices);
void writeTumPoses(const std::filesystem::path& path, const std::vector<StampedPose>& poses);

// CARLA actor transform file: line 1 timestamp, line 2 "x y z roll pitch yaw".
struct CarlaActorTransform {
  double timestamp = 0;
  CarlaTransform transform;
};
CarlaActorTransform readCarlaActorTransform(const std::filesystem::path& path);
void writeCarlaActorTransform(const std::filesystem::path& path, const CarlaActorTransform& t);
// relative_transform.txt: one line "x y z roll pitch yaw".
CarlaTransform readCarlaRelativeTransform(const std::filesystem::path& path);
void writeCarlaRelativeTransform(const std::filesystem::path& path, const CarlaTransform& t);

// KITTI calib.txt: returns Tr (velodyne -> camera 0) as written.
Eigen::Matrix4d readKittiCalibTr(const std::filesystem::path& path);

}  // namespace lidarloc
