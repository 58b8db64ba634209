#pragma once
// ROS1 bags (format 2.0, any chunk compression) as recordings, read through Debian's
// rosbag_storage; each scan is read from the bag when it is loaded, so memory does not
// grow with the bag.
//
// Scans: the sensor_msgs/PointCloud2 topic given, else the bag's only one, else
// /carla/ego_vehicle/lidar (carla-ros-bridge). Timestamps: each cloud's header.stamp.
// Ground truth: the nav_msgs/Odometry or geometry_msgs/PoseStamped topic given, else
// /carla/ego_vehicle/odometry, else the bag's only such topic; interpolated at the
// scans' stamps and moved from the pose's child frame to the clouds' frame through the
// transforms on /tf_static (and rigid ones on /tf). No such topic: no ground truth.
// (bag_recording.h holds what ROS1 and ROS2 bags share.)
#include <filesystem>

#include "pipeline/recording/recording.h"

namespace lidarloc {

// A regular file that starts with ROS1's "#ROSBAG V2.0" line.
bool isRos1Bag(const std::filesystem::path& path);
Recording openRos1Bag(const std::filesystem::path& bag, const RecordingOptions& options);

}  // namespace lidarloc
