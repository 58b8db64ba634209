#include "pipeline/recording/bag_recording.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <optional>
#include <set>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::bag {
namespace fs = std::filesystem;
namespace {

constexpr const char* kPointCloud2 = "sensor_msgs/PointCloud2";
constexpr const char* kOdometry = "nav_msgs/Odometry";
constexpr const char* kPoseStamped = "geometry_msgs/PoseStamped";
constexpr const char* kTfMessage = "tf2_msgs/TFMessage";
constexpr const char* kCarlaLidarTopic = "/carla/ego_vehicle/lidar";
constexpr const char* kCarlaOdometryTopic = "/carla/ego_vehicle/odometry";
// Ground truth is interpolated between poses at most this far apart [s]; a scan
// outside the poses' time span or in a longer gap has none.
constexpr double kMaxPoseGap = 0.5;
// A transform on /tf counts as a rigid mount when it never moves more than this.
constexpr double kRigidTolerance = 1e-4;  // m and rad

std::string frameName(const std::string& frame) {
  return !frame.empty() && frame.front() == '/' ? frame.substr(1) : frame;
}

std::string listTopics(const std::map<std::string, std::string>& topics, const std::string& datatype) {
  std::string s;
  for (const auto& [topic, type] : topics)
    if (datatype.empty() || type == datatype)
      s += (s.empty() ? "" : ", ") + topic + (datatype.empty() ? " (" + type + ")" : "");
  return s.empty() ? "none" : s;
}

// Runs decode, naming the bag, topic and message in what it throws.
template <typename Decode>
auto decoded(const MessageBag& bag, const std::string& where, Decode&& decode) {
  try {
    return decode();
  } catch (const rosmsg::MalformedMessage& e) {
    throw InputError(bag.path(), where + ": " + e.what());
  }
}

struct ScanEntry {
  MessageKey key;
  ScanHeader header;
};

class BagScans final : public ScanSource {
 public:
  BagScans(std::shared_ptr<const MessageBag> bag, std::string topic, std::vector<ScanEntry> entries)
      : bag_(std::move(bag)), topic_(std::move(topic)), entries_(std::move(entries)) {}

  ScanHeader header(std::size_t index) const override { return entries_.at(index).header; }

  PointCloud load(std::size_t index, ScanReadStats& stats) const override {
    const std::string where = topic_ + ", scan " + std::to_string(index);
    const Bytes bytes = bag_->read(topic_, entries_.at(index).key);
    PointCloud cloud = decoded(*bag_, where, [&] { return rosmsg::decodePoints(bag_->cloud(bytes), stats); });
    if (cloud.empty()) throw InputError(bag_->path(), where + ": no finite point");
    return cloud;
  }

 private:
  std::shared_ptr<const MessageBag> bag_;
  std::string topic_;
  std::vector<ScanEntry> entries_;
};

std::string chooseLidarTopic(const fs::path& path, const std::map<std::string, std::string>& topics,
                             const std::string& given) {
  if (!given.empty()) {
    const auto it = topics.find(given);
    if (it == topics.end())
      throw InputError(path, "has no topic " + given + "; its PointCloud2 topics: " + listTopics(topics, kPointCloud2));
    if (it->second != kPointCloud2)
      throw InputError(path, "topic " + given + " is " + it->second + ", not " + kPointCloud2);
    return given;
  }
  std::vector<std::string> clouds;
  for (const auto& [topic, type] : topics)
    if (type == kPointCloud2) clouds.push_back(topic);
  if (clouds.size() == 1) return clouds.front();
  if (topics.count(kCarlaLidarTopic) && topics.at(kCarlaLidarTopic) == kPointCloud2) return kCarlaLidarTopic;
  if (clouds.empty())
    throw InputError(path, "has no sensor_msgs/PointCloud2 topic; its topics: " + listTopics(topics, ""));
  throw InputError(
      path, "has several PointCloud2 topics (" + listTopics(topics, kPointCloud2) + "): choose one with --lidar-topic");
}

bool isPoseType(const std::string& type) { return type == kOdometry || type == kPoseStamped; }

std::optional<std::string> chooseGroundTruthTopic(const fs::path& path,
                                                  const std::map<std::string, std::string>& topics,
                                                  const std::string& given) {
  if (!given.empty()) {
    const auto it = topics.find(given);
    if (it == topics.end())
      throw InputError(path, "has no topic " + given + "; its Odometry topics: " + listTopics(topics, kOdometry) +
                                 "; PoseStamped topics: " + listTopics(topics, kPoseStamped));
    if (!isPoseType(it->second))
      throw InputError(path, "topic " + given + " is " + it->second + ", not " + kOdometry + " or " + kPoseStamped);
    return given;
  }
  if (topics.count(kCarlaOdometryTopic) && isPoseType(topics.at(kCarlaOdometryTopic))) return kCarlaOdometryTopic;
  std::vector<std::string> poses;
  for (const auto& [topic, type] : topics)
    if (isPoseType(type)) poses.push_back(topic);
  if (poses.size() == 1) return poses.front();
  return std::nullopt;
}

Pose checkedPose(const Eigen::Vector3d& t, const Eigen::Quaterniond& q, const fs::path& path,
                 const std::string& where) {
  if (!t.allFinite() || !q.coeffs().allFinite() || std::abs(q.norm() - 1) > 1e-3)
    throw InputError(path, where + ": not a pose (non-finite position or orientation not a unit quaternion)");
  return makePose(t, q.normalized());
}

struct StampedFramePose {
  double stamp = 0;
  Pose pose;  // of child in world
};

struct GroundTruthTrack {
  std::vector<StampedFramePose> poses;   // by stamp
  std::string world_frame, child_frame;  // child empty: the pose is the sensor's own
};

GroundTruthTrack readGroundTruth(const MessageBag& bag, const std::string& topic, const std::string& type) {
  GroundTruthTrack track;
  std::size_t index = 0;
  bag.forEach(topic, [&](const MessageKey&, const Bytes& bytes) {
    const std::string where = topic + ", message " + std::to_string(index++);
    const PoseMessage m =
        decoded(bag, where, [&] { return type == kOdometry ? bag.odometry(bytes) : bag.poseStamped(bytes); });
    const std::string world = frameName(m.frame_id), child = frameName(m.child_frame_id);
    if (track.poses.empty()) {
      track.world_frame = world;
      track.child_frame = child;
    } else if (world != track.world_frame || child != track.child_frame) {
      throw InputError(bag.path(), where + ": frames '" + world + "' -> '" + child +
                                       "' differ from the first pose's '" + track.world_frame + "' -> '" +
                                       track.child_frame + "'");
    }
    track.poses.push_back({m.stamp, checkedPose(m.position, m.orientation, bag.path(), where)});
    return true;
  });
  std::stable_sort(track.poses.begin(), track.poses.end(),
                   [](const StampedFramePose& a, const StampedFramePose& b) { return a.stamp < b.stamp; });
  return track;
}

struct TransformEdge {
  Pose transform;  // child in parent
  bool rigid = true;
};
using TransformGraph = std::map<std::pair<std::string, std::string>, TransformEdge>;  // (parent, child)

void readTransforms(const MessageBag& bag, const std::string& topic, bool is_static, TransformGraph& graph) {
  std::size_t index = 0;
  bag.forEach(topic, [&](const MessageKey&, const Bytes& bytes) {
    const std::string where = topic + ", message " + std::to_string(index++);
    for (const TransformMessage& t : decoded(bag, where, [&] { return bag.transforms(bytes); })) {
      const auto key = std::make_pair(frameName(t.parent), frameName(t.child));
      const Pose pose = checkedPose(t.translation, t.rotation, bag.path(), where);
      const auto [it, inserted] = graph.emplace(key, TransformEdge{pose, true});
      if (inserted) continue;
      if (is_static) {
        it->second = TransformEdge{pose, true};
      } else {
        const Pose change = it->second.transform.inverse() * pose;
        if (change.translation().norm() > kRigidTolerance || rotationAngle(change.rotation()) > kRigidTolerance)
          it->second.rigid = false;
      }
    }
    return true;
  });
}

// The pose of frame `to` in frame `from` through rigid transforms, if they connect.
std::optional<Pose> chainTransforms(const TransformGraph& graph, const std::string& from, const std::string& to) {
  std::map<std::string, Pose> reached = {{from, Pose::Identity()}};
  std::deque<std::string> queue = {from};
  while (!queue.empty()) {
    const std::string frame = queue.front();
    queue.pop_front();
    if (frame == to) return reached.at(frame);
    for (const auto& [key, edge] : graph) {
      if (!edge.rigid) continue;
      const bool down = key.first == frame, up = key.second == frame;
      if (!down && !up) continue;
      const std::string& next = down ? key.second : key.first;
      if (reached.count(next)) continue;
      reached[next] = reached.at(frame) * (down ? edge.transform : edge.transform.inverse());
      queue.push_back(next);
    }
  }
  return std::nullopt;
}

std::optional<Pose> interpolateAt(const std::vector<StampedFramePose>& poses, double stamp) {
  constexpr double kSameTime = 1e-6;
  const auto after = std::lower_bound(poses.begin(), poses.end(), stamp - kSameTime,
                                      [](const StampedFramePose& p, double t) { return p.stamp < t; });
  if (after == poses.end()) return std::nullopt;
  if (std::abs(after->stamp - stamp) <= kSameTime) return after->pose;
  if (after == poses.begin()) return std::nullopt;
  const auto before = after - 1;
  if (after->stamp - before->stamp > kMaxPoseGap) return std::nullopt;
  return interpolatePose(before->pose, after->pose, (stamp - before->stamp) / (after->stamp - before->stamp));
}

std::string describePose(const Pose& pose) {
  const RollPitchYaw rpy = rpyFromRotation(pose.rotation());
  char s[160];
  std::snprintf(s, sizeof s, "translation (%.3f, %.3f, %.3f) m, roll/pitch/yaw (%.2f, %.2f, %.2f) deg",
                pose.translation().x(), pose.translation().y(), pose.translation().z(), rpy.roll * kDegreesPerRadian,
                rpy.pitch * kDegreesPerRadian, rpy.yaw * kDegreesPerRadian);
  return s;
}

bool isTfTopic(const std::map<std::string, std::string>& topics, const std::string& topic) {
  const auto it = topics.find(topic);
  return it != topics.end() && (it->second == kTfMessage || it->second == "tf/tfMessage");
}

// --gt-frames PARENT,CHILD: the transforms from PARENT to CHILD on /tf.
GroundTruthTrack readTfTrack(const MessageBag& bag, const std::map<std::string, std::string>& topics,
                             const std::string& frames) {
  const std::size_t comma = frames.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 == frames.size() ||
      frames.find(',', comma + 1) != std::string::npos)
    throw InputError(bag.path(), "--gt-frames wants PARENT,CHILD, not '" + frames + "'");
  GroundTruthTrack track;
  track.world_frame = frameName(frames.substr(0, comma));
  track.child_frame = frameName(frames.substr(comma + 1));
  if (!isTfTopic(topics, "/tf")) throw InputError(bag.path(), "--gt-frames: the bag has no /tf topic");
  std::set<std::string> pairs;
  std::size_t index = 0;
  bag.forEach("/tf", [&](const MessageKey&, const Bytes& bytes) {
    const std::string where = "/tf, message " + std::to_string(index++);
    for (const TransformMessage& t : decoded(bag, where, [&] { return bag.transforms(bytes); })) {
      const std::string parent = frameName(t.parent), child = frameName(t.child);
      if (parent == track.world_frame && child == track.child_frame)
        track.poses.push_back({t.stamp, checkedPose(t.translation, t.rotation, bag.path(), where)});
      else if (pairs.size() < 20)
        pairs.insert("'" + parent + "' -> '" + child + "'");
    }
    return true;
  });
  if (track.poses.empty()) {
    std::string list;
    for (const std::string& p : pairs) list += (list.empty() ? "" : ", ") + p;
    throw InputError(bag.path(), "/tf has no transform from '" + track.world_frame + "' to '" + track.child_frame +
                                     "'; it has " + (list.empty() ? "none" : list));
  }
  std::stable_sort(track.poses.begin(), track.poses.end(),
                   [](const StampedFramePose& a, const StampedFramePose& b) { return a.stamp < b.stamp; });
  return track;
}

// Ground truth of each frame: the track interpolated at the scans' stamps, times the
// mount of the cloud's frame on the track's child frame.
void assignGroundTruth(const MessageBag& bag, const std::map<std::string, std::string>& topics,
                       const GroundTruthTrack& track, const std::string& source, const std::string& cloud_frame,
                       std::vector<FrameInfo>& frames, std::vector<std::string>& conventions) {
  const std::string child = track.child_frame.empty() ? cloud_frame : track.child_frame;
  Pose mount = Pose::Identity();
  std::string mount_note;
  if (child != cloud_frame) {
    TransformGraph graph;
    for (const char* tf_topic : {"/tf_static", "/tf"})
      if (isTfTopic(topics, tf_topic)) readTransforms(bag, tf_topic, std::string(tf_topic) == "/tf_static", graph);
    const std::optional<Pose> found = chainTransforms(graph, child, cloud_frame);
    if (!found)
      throw InputError(bag.path(), "ground truth (" + source + ") is the pose of '" + child +
                                       "' but the scans are in '" + cloud_frame +
                                       "', and neither /tf_static nor a fixed /tf transform connects them");
    mount = *found;
    mount_note = "; '" + cloud_frame + "' in '" + child + "' from /tf_static or fixed /tf: " + describePose(mount);
  }
  std::size_t covered = 0;
  for (FrameInfo& f : frames)
    if (const std::optional<Pose> pose = interpolateAt(track.poses, f.timestamp)) {
      f.ground_truth = *pose * mount;
      ++covered;
    }
  conventions.push_back("ground truth: " + source + ", the pose of '" + child + "' in '" + track.world_frame +
                        "', interpolated at the scans' stamps (" + std::to_string(covered) + " of " +
                        std::to_string(frames.size()) + " scans within " + std::to_string(kMaxPoseGap).substr(0, 3) +
                        " s of a pose on both sides)" + mount_note);
}

}  // namespace

Recording openBagRecording(std::shared_ptr<const MessageBag> bag, Layout layout, const RecordingOptions& options) {
  const fs::path& path = bag->path();
  const std::map<std::string, std::string> topics = bag->topics();
  const std::string lidar_topic = chooseLidarTopic(path, topics, options.lidar_topic);
  if (!options.gt_topic.empty() && !options.gt_frames.empty())
    throw InputError(path, "give --gt-topic or --gt-frames, not both");
  const std::optional<std::string> gt_topic =
      options.gt_frames.empty() ? chooseGroundTruthTopic(path, topics, options.gt_topic) : std::nullopt;

  std::vector<FrameInfo> frames;
  std::vector<ScanEntry> entries;
  std::string cloud_frame, fields;
  Progress progress("reading " + lidar_topic + " of " + path.filename().string(), 0, "scans");
  bag->forEach(lidar_topic, [&](const MessageKey& key, const Bytes& bytes) {
    const std::string where = lidar_topic + ", scan " + std::to_string(frames.size());
    const rosmsg::PointCloud2View cloud = decoded(*bag, where, [&] { return bag->cloud(bytes); });
    const std::string frame = frameName(cloud.frame_id);
    if (frames.empty()) {
      cloud_frame = frame;
      fields = rosmsg::describeFields(cloud);
    } else if (frame != cloud_frame) {
      throw InputError(path, where + ": in frame '" + frame + "', the scans before it in '" + cloud_frame + "'");
    }
    ScanEntry entry;
    entry.key = key;
    entry.header.points = cloud.points();
    entry.header.has_intensity = rosmsg::hasIntensityField(cloud);
    entry.header.has_time = rosmsg::hasTimeField(cloud);
    entries.push_back(entry);
    FrameInfo info;
    info.id = static_cast<std::int64_t>(frames.size());
    info.timestamp = cloud.stamp;
    info.scan_path = path;
    frames.push_back(info);
    progress.advance();
    throwIfInterrupted();
    return true;
  });
  progress.finish();
  if (frames.empty()) throw InputError(path, "topic " + lidar_topic + " has no messages");

  std::vector<std::string> conventions = {
      bag->formatName() + ": scans from " + kPointCloud2 + " on " + lidar_topic + " in frame '" + cloud_frame + "' (" +
      fields + "), right-handed (REP 103); frame ids count the scans from 0; timestamps from header.stamp"};
  if (!options.gt_frames.empty()) {
    assignGroundTruth(*bag, topics, readTfTrack(*bag, topics, options.gt_frames), "/tf", cloud_frame, frames,
                      conventions);
  } else if (gt_topic) {
    const GroundTruthTrack track = readGroundTruth(*bag, *gt_topic, topics.at(*gt_topic));
    if (track.poses.empty()) throw InputError(path, "ground-truth topic " + *gt_topic + " has no messages");
    assignGroundTruth(*bag, topics, track, topics.at(*gt_topic) + " on " + *gt_topic, cloud_frame, frames, conventions);
  } else {
    conventions.push_back("no ground truth: the bag has no " + std::string(kOdometry) + " or " + kPoseStamped +
                          " topic to take it from (or several: choose one with --gt-topic)");
  }
  return Recording(layout, path, std::move(frames), std::move(conventions), false,
                   std::make_shared<const BagScans>(bag, lidar_topic, std::move(entries)));
}

}  // namespace lidarloc::bag
