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

// What both ROS2 storages (.db3 and .mcap) share: every message they read is CDR.
class CdrMessageBag : public bag::MessageBag {
 public:
  rosmsg::PointCloud2View cloud(const bag::Bytes& message) const final;
  bag::PoseMessage odometry(const bag::Bytes& message) const final;
  bag::PoseMessage poseStamped(const bag::Bytes& message) const final;
  std::vector<bag::TransformMessage> transforms(const bag::Bytes& message) const final;
};

}  // namespace lidarloc::ros2
