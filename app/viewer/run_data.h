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
#include <utility>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/recording.h"
#include "pipeline/results/frames_csv.h"

namespace lidarloc::viewer {

// One row of a method's frames.csv: the registration report of one frame.
using FrameReport = results::FrameRow;

// Reads frames.csv (pipeline/results' rules) and checks that it has every column the
// viewer shows; throws InputError with file and line.
std::vector<FrameReport> readFrameReports(const std::filesystem::path& path);

struct MethodResults {
  std::string name;
  std::filesystem::path folder;
  std::vector<Pose> poses;           // sensor poses, one per frame (poses_kitti.txt)
  std::vector<FrameReport> reports;  // empty when frames.csv is absent
  nlohmann::json run_info;           // run.json, or null
  // A slam run's accepted loop closures (loops.csv): pairs of indices into poses.
  std::vector<std::pair<std::size_t, std::size_t>> loop_closures;
};

struct ViewerData {
  std::optional<Recording> recording;
  std::vector<MethodResults> methods;
  std::vector<Pose> reference;     // ground truth sensor poses, empty when there is none
  std::vector<double> timestamps;  // one per frame
  // A prior map folder to show (`view --prior-map`, else the one a `lidarloc localize`
  // run's run.json names, when it is there); empty when none.
  std::filesystem::path prior_map;
  // The evaluation as metrics.json holds it ({"methods": [...]}): the file of
  // `lidarloc eval` when there is one, else computed here against the reference.
  nlohmann::json metrics;
  std::string metrics_source;    // where the metrics come from, for the panel
  std::string evaluation_error;  // why there are none, when evaluating failed
  // Per method, per frame: ATE translation error [m] after the evaluation's alignment
  // (NaN at frames without an associated pose); empty without an evaluation.
  std::vector<std::vector<double>> ate_errors;

  std::size_t frameCount() const { return timestamps.size(); }
  bool hasScans() const;
  bool hasReference() const { return !reference.empty(); }
};

// Opens what `lidarloc view` was given. results: a `lidarloc run` folder, or empty;
// recording: a recording folder, or empty (then run.json's recording path is used
// when it exists). Either may be a recording alone. metrics: metrics.json of
// `lidarloc eval` (or its folder), or empty to look for RESULTS/metrics.json and
// RESULTS/eval/metrics.json. prior_map: a map folder of `lidarloc map`, or empty.
// Throws InputError naming the file when something is missing, malformed or
// inconsistent (frame counts differ, a prior map that is not one).
ViewerData loadViewerData(const std::filesystem::path& results, const std::filesystem::path& recording,
                          const std::filesystem::path& metrics = {}, const std::filesystem::path& prior_map = {});

}  // namespace lidarloc::viewer
