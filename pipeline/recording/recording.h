#pragma once
// A recording: a sequence of frames (scan + id + timestamp + optional ground-truth
// sensor pose). Opening one reads only metadata (file lists, poses, times); scans are
// loaded one at a time with load(), so long recordings stream.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"

namespace lidarloc {

enum class Layout { Carla, KittiOdometry, ScanFolder };
const char* layoutName(Layout layout);

struct FrameInfo {
  std::int64_t id = 0;     // from the file name where it has a number, else the index
  double timestamp = 0;    // seconds
  std::optional<Pose> ground_truth;  // sensor pose in the recording's world frame
  std::filesystem::path scan_path;
};

struct Frame {
  FrameInfo info;
  PointCloud cloud;
  std::size_t dropped_nonfinite = 0;
};

class Recording {
 public:
  // Detects the layout of a folder and reads its metadata; throws InputError on any
  // malformed or inconsistent file.
  static Recording open(const std::filesystem::path& root);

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

  // For readers (layouts.cpp); not for general use.
  Recording(Layout layout, std::filesystem::path root, std::vector<FrameInfo> frames,
            std::vector<std::string> conventions, bool scans_left_handed);

 private:
  Layout layout_;
  std::filesystem::path root_;
  std::vector<FrameInfo> frames_;
  std::vector<std::string> conventions_;
  bool scans_left_handed_ = false;  // CARLA: mirror y on load
};

}  // namespace lidarloc
