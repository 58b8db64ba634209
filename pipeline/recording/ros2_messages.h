#pragma once
// The ROS2 messages lidarloc reads besides PointCloud2 (pointcloud2.h), decoded from CDR
// (nav_msgs/Odometry, geometry_msgs/PoseStamped, tf2_msgs/TFMessage), for both ROS2
// storages. Throw rosmsg::MalformedMessage.
#include <string>
#include <vector>

#include "pipeline/recording/bag_recording.h"

namespace lidarloc::ros2 {

// "sensor_msgs/msg/PointCloud2" -> "sensor_msgs/PointCloud2", as ROS1 spells types.
std::string ros1TypeName(std::string type);

bag::PoseMessage odometry(const bag::Bytes& message);
bag::PoseMessage poseStamped(const bag::Bytes& message);
std::vector<bag::TransformMessage> transforms(const bag::Bytes& message);

}  // namespace lidarloc::ros2
