#include "pipeline/recording/recording.h"

#include <algorithm>
#include <cctype>
#include <map>

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/geometry/carla.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/ros1_bag.h"
#include "pipeline/recording/ros2_bag.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

constexpr double kAssumedFrameRate = 10.0;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool isScanFile(const fs::path& p) {
  const std::string ext = lower(p.extension().string());
  return ext == ".pcd" || ext == ".ply" || ext == ".bin";
}

// The files of dir that keep() takes, sorted. One of those names that is not a regular
// file (a FIFO, a device, a dangling link) is an error, not a file to skip.
std::vector<fs::path> listFiles(const fs::path& dir, bool (*keep)(const fs::path&)) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!keep(entry.path())) continue;
    requireRegularFile(entry.path());
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Frame id from a file stem made of digits ("000263"), else -1.
std::int64_t idFromName(const fs::path& p) {
  const std::string stem = p.stem().string();
  if (stem.empty() || stem.size() > 18 || !std::all_of(stem.begin(), stem.end(), ::isdigit)) return -1;
  return std::stoll(stem);
}

std::optional<fs::path> firstExisting(const fs::path& root, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (fs::exists(root / n)) return root / n;
  return std::nullopt;
}

void assignIds(std::vector<FrameInfo>& frames) {
  bool numeric = true;
  for (const auto& f : frames) numeric = numeric && idFromName(f.scan_path) >= 0;
  for (std::size_t i = 0; i < frames.size(); ++i)
    frames[i].id = numeric ? idFromName(frames[i].scan_path) : static_cast<std::int64_t>(i);
}

void applyTimes(std::vector<FrameInfo>& frames, const std::optional<fs::path>& times_file,
                std::vector<std::string>& conventions) {
  if (times_file) {
    const std::vector<double> times = readTimes(*times_file);
    if (times.size() != frames.size())
      throw InputError(*times_file, "has " + std::to_string(times.size()) + " times but the recording has " +
                                        std::to_string(frames.size()) + " scans");
    for (std::size_t i = 0; i < frames.size(); ++i) frames[i].timestamp = times[i];
    conventions.push_back("timestamps from " + times_file->filename().string());
  } else {
    for (std::size_t i = 0; i < frames.size(); ++i) frames[i].timestamp = i / kAssumedFrameRate;
    conventions.push_back("no times file: timestamps assume 10 Hz");
  }
}

// ---------------------------------------------------------------- CARLA / thesis
Recording openCarla(const fs::path& root) {
  const auto clouds_dir = firstExisting(root, {"pointclouds", "point_clouds"});
  const auto transforms_dir = firstExisting(root, {"actortransforms", "actor_transforms"});
  if (!transforms_dir) throw InputError(root, "CARLA layout without actortransforms/ (or actor_transforms/)");
  const auto mount_file = firstExisting(root, {"relative_transform.txt"});
  if (!mount_file) throw InputError(root / "relative_transform.txt", "missing: the LIDAR mount on the vehicle");
  const Pose mount = poseFromCarla(readCarlaRelativeTransform(*mount_file));

  std::vector<std::string> conventions = {
      "CARLA world is left-handed (x forward, y right, z up), degrees; converted to right-handed by mirroring y "
      "(S = diag(1,-1,1)): poses S M S, translations and points S p",
      "in lidarloc RPY (R = Rz(yaw) Ry(pitch) Rx(roll)): roll = roll_carla, pitch = -pitch_carla, yaw = -yaw_carla",
      "ground truth is the sensor pose: vehicle pose * relative_transform.txt (mount)"};

  std::vector<FrameInfo> frames;
  auto poseFor = [&](std::int64_t id, const fs::path& expected) {
    if (!fs::exists(expected)) throw InputError(expected, "missing actor transform for frame " + std::to_string(id));
    const CarlaActorTransform t = readCarlaActorTransform(expected);
    return std::make_pair(t.timestamp, Pose(poseFromCarla(t.transform) * mount));
  };
  auto transformPath = [&](std::int64_t id) {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.txt", static_cast<long long>(id));
    return *transforms_dir / name;
  };
  if (clouds_dir) {
    for (const fs::path& scan : listFiles(*clouds_dir, isScanFile)) {
      const std::int64_t id = idFromName(scan);
      if (id < 0) throw InputError(scan, "CARLA scans must be named by frame number (NNNNNN.ply)");
      FrameInfo f;
      f.id = id;
      f.scan_path = scan;
      fs::path tp = transformPath(id);
      if (!fs::exists(tp)) tp = *transforms_dir / (scan.stem().string() + ".txt");
      const auto [stamp, pose] = poseFor(id, tp);
      f.timestamp = stamp;
      f.ground_truth = pose;
      frames.push_back(f);
    }
    if (frames.empty()) throw InputError(*clouds_dir, "no .ply/.pcd/.bin scans");
  } else {
    conventions.push_back("no point clouds folder: poses only");
    for (const fs::path& t : listFiles(*transforms_dir, [](const fs::path& p) { return p.extension() == ".txt"; })) {
      const std::int64_t id = idFromName(t);
      if (id < 0) throw InputError(t, "actor transforms must be named by frame number (NNNNNN.txt)");
      FrameInfo f;
      f.id = id;
      const auto [stamp, pose] = poseFor(id, t);
      f.timestamp = stamp;
      f.ground_truth = pose;
      frames.push_back(f);
    }
    if (frames.empty()) throw InputError(*transforms_dir, "no actor transform files");
  }
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i].timestamp < frames[i - 1].timestamp)
      throw InputError(transformPath(frames[i].id),
                       "timestamp goes backwards from frame " + std::to_string(frames[i - 1].id));
  return Recording(Layout::Carla, root, std::move(frames), std::move(conventions), true);
}

// ---------------------------------------------------------------- KITTI odometry
Recording openKitti(const fs::path& root) {
  const fs::path velodyne = root / "velodyne";
  std::vector<FrameInfo> frames;
  for (const fs::path& scan : listFiles(velodyne, [](const fs::path& p) { return lower(p.extension()) == ".bin"; })) {
    FrameInfo f;
    f.scan_path = scan;
    frames.push_back(f);
  }
  if (frames.empty()) throw InputError(velodyne, "no .bin scans");
  assignIds(frames);
  std::vector<std::string> conventions = {"KITTI velodyne frame: x forward, y left, z up (right-handed)"};
  applyTimes(frames, firstExisting(root, {"times.txt"}), conventions);

  const std::string seq = fs::absolute(root).lexically_normal().filename().string();
  std::optional<fs::path> poses_file = firstExisting(root, {"poses.txt"});
  for (const fs::path& candidate :
       {root / "poses" / (seq + ".txt"), root.parent_path().parent_path() / "poses" / (seq + ".txt")})
    if (!poses_file && fs::exists(candidate)) poses_file = candidate;
  if (poses_file) {
    const std::vector<Eigen::Matrix4d> cam = readKittiMatrices(*poses_file);
    if (cam.size() != frames.size())
      throw InputError(*poses_file, "has " + std::to_string(cam.size()) + " poses but velodyne/ has " +
                                        std::to_string(frames.size()) + " scans");
    const auto calib = firstExisting(root, {"calib.txt"});
    if (!calib) throw InputError(root / "calib.txt", "missing: needed to express camera poses in the LIDAR frame");
    const Eigen::Matrix4d tr_as_written = readKittiCalibTr(*calib);
    const Pose tr = rigidPoseOf(tr_as_written);
    const Eigen::Matrix4d tr_inverse_as_written = tr_as_written.inverse();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      frames[i].ground_truth = tr.inverse() * rigidPoseOf(cam[i]) * tr;
      frames[i].ground_truth_as_written = tr_inverse_as_written * cam[i] * tr_as_written;
    }
    conventions.push_back("ground truth: camera-frame poses from " + poses_file->filename().string() +
                          " expressed in the LIDAR frame as inv(Tr) * P * Tr (calib.txt)");
  }
  return Recording(Layout::KittiOdometry, root, std::move(frames), std::move(conventions), false);
}

// ---------------------------------------------------------------- folder of scans
Recording openScanFolder(const fs::path& root, const fs::path& scans_dir) {
  std::vector<FrameInfo> frames;
  for (const fs::path& scan : listFiles(scans_dir, isScanFile)) {
    FrameInfo f;
    f.scan_path = scan;
    frames.push_back(f);
  }
  if (frames.empty()) throw InputError(scans_dir, "no .pcd, .ply or .bin scans");
  assignIds(frames);
  std::vector<std::string> conventions = {"scans are taken as given: right-handed sensor frame"};
  const auto times_file = firstExisting(root, {"times.txt", "timestamps.txt"});
  const auto poses_file = firstExisting(root, {"poses.txt", "poses_kitti.txt", "poses_tum.txt", "groundtruth.txt"});
  if (poses_file && detectTrajectoryFormat(*poses_file) == TrajectoryFormat::Tum) {
    const std::vector<StampedPose> poses = readTumPoses(*poses_file);
    if (poses.size() != frames.size())
      throw InputError(*poses_file, "has " + std::to_string(poses.size()) + " poses but the folder has " +
                                        std::to_string(frames.size()) + " scans");
    if (times_file) {
      applyTimes(frames, times_file, conventions);
    } else {
      for (std::size_t i = 0; i < frames.size(); ++i) frames[i].timestamp = poses[i].timestamp;
      conventions.push_back("timestamps from the TUM poses");
    }
    for (std::size_t i = 0; i < frames.size(); ++i) frames[i].ground_truth = poses[i].pose;
    conventions.push_back("ground truth: TUM poses from " + poses_file->filename().string() + ", one per scan");
  } else {
    applyTimes(frames, times_file, conventions);
    if (poses_file) {
      const std::vector<Eigen::Matrix4d> poses = readKittiMatrices(*poses_file);
      if (poses.size() != frames.size())
        throw InputError(*poses_file, "has " + std::to_string(poses.size()) + " poses but the folder has " +
                                          std::to_string(frames.size()) + " scans");
      for (std::size_t i = 0; i < frames.size(); ++i) {
        frames[i].ground_truth = rigidPoseOf(poses[i]);
        frames[i].ground_truth_as_written = poses[i];
      }
      conventions.push_back("ground truth: KITTI 3x4 poses from " + poses_file->filename().string() +
                            ", one per scan, in the sensor frame");
    }
  }
  return Recording(Layout::ScanFolder, root, std::move(frames), std::move(conventions), false);
}

}  // namespace

const char* layoutName(Layout layout) {
  switch (layout) {
    case Layout::Carla:
      return "carla";
    case Layout::KittiOdometry:
      return "kitti-odometry";
    case Layout::ScanFolder:
      return "scan-folder";
    case Layout::Ros1Bag:
      return "ros1-bag";
    case Layout::Ros2Bag:
      return "ros2-bag";
  }
  return "?";
}

bool isBagPath(const fs::path& path) { return isRos1Bag(path) || isRos2Bag(path) || path.extension() == ".bag"; }

Recording::Recording(Layout layout, fs::path root, std::vector<FrameInfo> frames, std::vector<std::string> conventions,
                     bool scans_left_handed, std::shared_ptr<const ScanSource> scans)
    : layout_(layout),
      root_(std::move(root)),
      frames_(std::move(frames)),
      conventions_(std::move(conventions)),
      scans_left_handed_(scans_left_handed),
      scans_(std::move(scans)) {}

Recording Recording::open(const fs::path& root, const RecordingOptions& options) {
  Recording recording = openLayout(root, options);
  // Inputs from here on (by real path): no output of the command may replace them.
  noteInput(root);
  fs::path last_scan;
  for (const FrameInfo& f : recording.frames())
    if (!f.scan_path.empty() && f.scan_path != last_scan) noteInput(last_scan = f.scan_path);
  return recording;
}

Recording Recording::openLayout(const fs::path& root, const RecordingOptions& options) {
  if (!fs::exists(root)) throw InputError(root, "recording not found");
  if (isRos1Bag(root)) return openRos1Bag(root, options);
  if (isRos2Bag(root)) return openRos2Bag(root, options);
  if (root.extension() == ".bag")
    throw InputError(root, "is not a ROS1 bag (format 2.0): it does not start with #ROSBAG V2.0");
  if (!options.empty()) throw InputError(root, "--lidar-topic, --gt-topic and --gt-frames apply to ROS bags only");
  if (!fs::is_directory(root)) throw InputError(root, "neither a recording folder (scans and poses) nor a ROS1 .bag");
  if (firstExisting(root, {"pointclouds", "point_clouds", "actortransforms", "actor_transforms"}))
    return openCarla(root);
  if (fs::is_directory(root / "velodyne")) return openKitti(root);
  if (fs::is_directory(root / "scans")) return openScanFolder(root, root / "scans");
  if (!listFiles(root, isScanFile).empty()) return openScanFolder(root, root);
  throw InputError(root,
                   "no recording layout found: expected pointclouds/ + actortransforms/ (CARLA), velodyne/ (KITTI "
                   "odometry), scans/ or .pcd/.ply/.bin files");
}

bool Recording::hasGroundTruth() const {
  return !frames_.empty() &&
         std::all_of(frames_.begin(), frames_.end(), [](const FrameInfo& f) { return f.ground_truth.has_value(); });
}

ScanHeader Recording::scanHeader(std::size_t index) const {
  const FrameInfo& info = frames_.at(index);
  if (info.scan_path.empty()) throw InputError(root_, "this recording has poses only, no scans");
  return scans_ ? scans_->header(index) : readScanHeader(info.scan_path);
}

Frame Recording::load(std::size_t index) const {
  const FrameInfo& info = frames_.at(index);
  if (info.scan_path.empty()) throw InputError(root_, "this recording has poses only, no scans");
  Frame frame;
  frame.info = info;
  ScanReadStats stats;
  frame.cloud = scans_ ? scans_->load(index, stats) : readScan(info.scan_path, &stats);
  frame.dropped_nonfinite = stats.dropped_nonfinite;
  if (scans_left_handed_)
    for (auto& p : frame.cloud.points) p.y() = -p.y();
  return frame;
}

}  // namespace lidarloc
