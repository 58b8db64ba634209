#pragma once
// What `lidarloc render` and `lidarloc report` share: their evaluation and figure
// options, the evaluation itself, and rendering a list of figures to PNG files.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/evaluation/evaluation.h"
#include "plots/figure_set.h"
#include "viz/figure.h"

namespace lidarloc::app {

struct FigureCommandOptions {
  std::vector<std::string> results;
  std::string ground_truth;
  RecordingOptions bag_topics;  // of a ground truth that is a ROS bag
  std::string out;
  std::string size = "1600x1000";
  std::string alignment = "origin";
  std::vector<double> segments;  // empty: chosen for the path length
  std::string association = "auto";
  double max_time_difference = 0.01;
  long long pair_frame = -1;  // -1: the middle of the run
  std::size_t map_scans = 60;
  double map_voxel = 0.2;
  bool force = false;

  viz::ImageSize imageSize() const;
  plots::FigureSetOptions figureSetOptions() const;
  // What `command` may replace: its inputs are the results and the ground truth.
  OutputPolicy outputPolicy(const std::string& command) const;
};

// Adds --gt, --lidar-topic, --gt-topic, --out, --force, --size, --align, --segments, --associate, --t-max-diff, --pair,
// --map-scans and --map-voxel to a subcommand (RESULTS is added by the caller).
void addFigureOptions(CLI::App* command, FigureCommandOptions& options, const std::string& default_out);

// The ground truth of --gt and the recording it comes from (none for a trajectory
// file), opened once: opening a bag reads all of it.
struct FigureGroundTruth {
  std::optional<Recording> recording;
  evaluation::GroundTruth ground_truth;
  const Recording* recordingOrNull() const { return recording ? &*recording : nullptr; }
};
FigureGroundTruth loadFigureGroundTruth(const FigureCommandOptions& options);

// Evaluates the results against the ground truth; the KITTI drift uses the given
// segment lengths, or ones that fit the ground-truth path.
evaluation::Evaluation evaluateForFigures(const FigureCommandOptions& options,
                                          const evaluation::GroundTruth& ground_truth);

struct RenderedFigure {
  std::string file;  // name inside the folder
  std::string caption;
  std::string png;  // the file's bytes
};

// Builds and renders every job into dir (which must exist), showing progress.
std::vector<RenderedFigure> renderFigures(const std::vector<plots::FigureJob>& jobs, const std::filesystem::path& dir,
                                          viz::ImageSize size, std::string* backend_description = nullptr);

// The whole of `lidarloc report`: evaluation, figures, metrics, index.html and
// report.md written atomically into options.out. Returns the path of index.html.
std::filesystem::path writeReport(const FigureCommandOptions& options);

}  // namespace lidarloc::app
