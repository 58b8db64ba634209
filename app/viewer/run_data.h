#pragma once
// What the viewer shows, read from disk without any GL: a `lidarloc run` results
// folder (one sub-folder per method, formats in the README) and/or a recording.
// Scans are not read here; see ScanCache and MapBuilder.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/recording.h"

namespace lidarloc::viewer {

// One row of a method's frames.csv: the registration report of one frame.
struct FrameReport {
  std::size_t frame_index = 0;
  std::int64_t frame_id = 0;
  double timestamp = 0;
  double fitness = 0;
  double inlier_ratio = 0;
  int iterations = 0;
  bool converged = false;
  std::size_t points_in = 0;
  std::size_t points_used = 0;
  double time_ms = 0;
  bool flagged = false;
  std::string reason;
};

// Reads frames.csv (header checked by name); throws InputError with file and line.
std::vector<FrameReport> readFrameReports(const std::filesystem::path& path);

struct MethodRun {
  std::string name;
  std::filesystem::path folder;
  std::vector<Pose> poses;             // sensor poses, one per frame (poses_kitti.txt)
  std::vector<FrameReport> reports;    // empty when frames.csv is absent
  nlohmann::json run_info;             // run.json, or null
  nlohmann::json metrics;              // metrics.json (from `lidarloc eval`), or null
};

struct ViewerData {
  std::optional<Recording> recording;
  std::vector<MethodRun> methods;
  std::vector<Pose> reference;    // ground truth sensor poses, empty when there is none
  std::vector<double> timestamps; // one per frame
  nlohmann::json metrics;         // RESULTS/metrics.json, or null

  std::size_t frameCount() const { return timestamps.size(); }
  bool hasScans() const;
  bool hasReference() const { return !reference.empty(); }
};

// Opens what `lidarloc view` was given. results: a `lidarloc run` folder, or empty;
// recording: a recording folder, or empty (then run.json's recording path is used
// when it exists). Either may be a recording alone. Throws InputError naming the
// file when something is missing, malformed or inconsistent (frame counts differ).
ViewerData loadViewerData(const std::filesystem::path& results, const std::filesystem::path& recording);

}  // namespace lidarloc::viewer
