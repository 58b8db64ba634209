#include "pipeline/recording/ros2_messages.h"

#include "pipeline/recording/cdr.h"

namespace lidarloc::ros2 {
namespace {

using rosmsg::CdrReader;

// builtin_interfaces/Time and std_msgs/Header as CDR holds them.
double readStamp(CdrReader& in) {
  const std::int32_t sec = in.read<std::int32_t>();
  const std::uint32_t nanosec = in.read<std::uint32_t>();
  return sec + nanosec * 1e-9;
}

Eigen::Vector3d readVector(CdrReader& in) {
  const double x = in.read<double>(), y = in.read<double>(), z = in.read<double>();
  return {x, y, z};
}

Eigen::Quaterniond readQuaternion(CdrReader& in) {
  const double x = in.read<double>(), y = in.read<double>(), z = in.read<double>(), w = in.read<double>();
  return {w, x, y, z};
}

bag::PoseMessage readPoseMessage(CdrReader& in, bool with_child) {
  bag::PoseMessage m;
  m.stamp = readStamp(in);
  m.frame_id = in.string();
  if (with_child) m.child_frame_id = in.string();
  m.position = readVector(in);
  m.orientation = readQuaternion(in);
  return m;
}

}  // namespace

std::string ros1TypeName(std::string type) {
  const std::size_t msg = type.find("/msg/");
  if (msg != std::string::npos) type.erase(msg, 4);
  return type;
}

bag::PoseMessage odometry(const bag::Bytes& m) {
  CdrReader in(m.data(), m.size());
  return readPoseMessage(in, true);
}

bag::PoseMessage poseStamped(const bag::Bytes& m) {
  CdrReader in(m.data(), m.size());
  return readPoseMessage(in, false);
}

std::vector<bag::TransformMessage> transforms(const bag::Bytes& m) {
  CdrReader in(m.data(), m.size());
  constexpr std::size_t kMinTransformBytes = 4 + 4 + 5 + 5 + 7 * 8;  // stamp, two 1-byte names, 7 doubles
  std::vector<bag::TransformMessage> transforms(in.sequenceLength(kMinTransformBytes));
  for (bag::TransformMessage& t : transforms) {
    t.stamp = readStamp(in);
    t.parent = in.string();
    t.child = in.string();
    t.translation = readVector(in);
    t.rotation = readQuaternion(in);
  }
  return transforms;
}

rosmsg::PointCloud2View CdrMessageBag::cloud(const bag::Bytes& message) const {
  return rosmsg::parseCdrPointCloud2(message.data(), message.size());
}
bag::PoseMessage CdrMessageBag::odometry(const bag::Bytes& message) const { return ros2::odometry(message); }
bag::PoseMessage CdrMessageBag::poseStamped(const bag::Bytes& message) const { return ros2::poseStamped(message); }
std::vector<bag::TransformMessage> CdrMessageBag::transforms(const bag::Bytes& message) const {
  return ros2::transforms(message);
}

}  // namespace lidarloc::ros2
