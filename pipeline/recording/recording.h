#pragma once
// A recording: a sequence of frames (scan + id + timestamp + optional ground-truth
// sensor pose). Opening one reads only metadata (file lists, poses, times); scans are
// loaded one at a time with load(), so long recordings stream.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc {

enum class Layout { Carla, KittiOdometry, ScanFolder, Ros1Bag, Ros2Bag };
const char* layoutName(Layout layout);

// A ROS bag of either version, by its content, extension or metadata.yaml; whether it
// can be read, Recording::open says.
bool isBagPath(const std::filesystem::path& path);

struct FrameInfo {
  std::int64_t id = 0;               // from the file name where it has a number, else the index
  double timestamp = 0;              // seconds
  std::optional<Pose> ground_truth;  // sensor pose in the recording's world frame
  // The same pose from the pose file's own values, where that file is KITTI's: its 3x3
  // part not corrected to a rotation (what the KITTI drift reads, as the devkit does).
  std::optional<Eigen::Matrix4d> ground_truth_as_written;
  std::filesystem::path scan_path;  // the scan file; in a bag, the bag
};

// Which topics of a ROS bag hold the scans and the ground truth; empty: chosen as
// ros1_bag.h describes. gt_frames "PARENT,CHILD" takes the ground truth from /tf
// instead. Other layouts take none.
struct RecordingOptions {
  std::string lidar_topic;
  std::string gt_topic;
  std::string gt_frames;
  bool empty() const { return lidar_topic.empty() && gt_topic.empty() && gt_frames.empty(); }
};

// Where the scans of a recording come from when they are not one file each (a bag).
class ScanSource {
 public:
  virtual ~ScanSource() = default;
  virtual PointCloud load(std::size_t index, ScanReadStats& stats) const = 0;
  virtual ScanHeader header(std::size_t index) const = 0;
};

struct Frame {
  FrameInfo info;
  PointCloud cloud;
  std::size_t dropped_nonfinite = 0;
};

class Recording {
 public:
  // Detects the layout of a folder (or a ROS bag) and reads its metadata;
  // throws InputError on any malformed or inconsistent file.
  static Recording open(const std::filesystem::path& root, const RecordingOptions& options = {});

  Layout layout() const { return layout_; }
  const std::filesystem::path& root() const { return root_; }
  std::size_t size() const { return frames_.size(); }
  const FrameInfo& info(std::size_t index) const { return frames_.at(index); }
  const std::vector<FrameInfo>& frames() const { return frames_; }
  bool hasGroundTruth() const;
  // Human-readable statements of the conventions applied when reading.
  const std::vector<std::string>& conventions() const { return conventions_; }

  // True when the files hold left-handed (CARLA) coordinates; load() converts them.
  // Thesis-format pair results of such a recording are written in that native frame.
  bool nativeFrameLeftHanded() const { return scans_left_handed_; }

  // Loads one scan, in lidarloc's right-handed sensor frame.
  Frame load(std::size_t index) const;
  // What one scan holds, without reading its points where the format allows.
  ScanHeader scanHeader(std::size_t index) const;

  // For the layout readers; not for general use. Without a scan source each frame's
  // scan_path is read as a scan file.
  Recording(Layout layout, std::filesystem::path root, std::vector<FrameInfo> frames,
            std::vector<std::string> conventions, bool scans_left_handed,
            std::shared_ptr<const ScanSource> scans = nullptr);

 private:
  static Recording openLayout(const std::filesystem::path& root, const RecordingOptions& options);
  Layout layout_;
  std::filesystem::path root_;
  std::vector<FrameInfo> frames_;
  std::vector<std::string> conventions_;
  bool scans_left_handed_ = false;  // CARLA: mirror y on load
  std::shared_ptr<const ScanSource> scans_;
};

}  // namespace lidarloc
