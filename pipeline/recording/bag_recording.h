#pragma once
// What the bag recordings of both ROS versions share: a bag seen as topics of typed
// messages, the four message types lidarloc reads decoded from the bag's own
// serialization, and the recording made of them (topic choice, ground truth
// interpolated at the scans and moved to the LIDAR, scans loaded one at a time).
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/recording/pointcloud2.h"
#include "pipeline/recording/recording.h"

namespace lidarloc::bag {

// Where a message is, to read it again: in a ROS1 bag its record time (ns) and place
// among the topic's messages at that time; in a ROS2 bag its file's index and row id.
struct MessageKey {
  std::int64_t primary = 0;
  std::int64_t secondary = 0;
};

// nav_msgs/Odometry or geometry_msgs/PoseStamped as stored (not yet checked).
struct PoseMessage {
  double stamp = 0;
  std::string frame_id, child_frame_id;  // child empty for a PoseStamped
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

// One geometry_msgs/TransformStamped of a tf2_msgs/TFMessage.
struct TransformMessage {
  double stamp = 0;
  std::string parent, child;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

using Bytes = std::vector<std::uint8_t>;

// A bag of either version. Implementations are safe to call from several threads.
// Decoders throw rosmsg::MalformedMessage; everything else throws InputError.
class MessageBag {
 public:
  virtual ~MessageBag() = default;
  virtual const std::filesystem::path& path() const = 0;
  virtual std::string formatName() const = 0;  // "ROS1 bag", ...
  // topic -> message type, spelled as in ROS1 ("sensor_msgs/PointCloud2")
  virtual std::map<std::string, std::string> topics() const = 0;
  // Each message of topic in time order; visit returns false to stop.
  using Visitor = std::function<bool(const MessageKey&, const Bytes&)>;
  virtual void forEach(const std::string& topic, const Visitor& visit) const = 0;
  virtual Bytes read(const std::string& topic, const MessageKey& key) const = 0;

  virtual rosmsg::PointCloud2View cloud(const Bytes& message) const = 0;
  virtual PoseMessage odometry(const Bytes& message) const = 0;
  virtual PoseMessage poseStamped(const Bytes& message) const = 0;
  virtual std::vector<TransformMessage> transforms(const Bytes& message) const = 0;
};

// The recording of a bag: scans from options.lidar_topic (else the only PointCloud2
// topic, else /carla/ego_vehicle/lidar), ground truth as ros1_bag.h describes.
Recording openBagRecording(std::shared_ptr<const MessageBag> bag, Layout layout, const RecordingOptions& options);

}  // namespace lidarloc::bag
