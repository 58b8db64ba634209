#include "app/figure_output.h"

#include <cstdio>

#include "app/commands.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "viz/image.h"
#include "viz/offscreen.h"

namespace lidarloc::app {
namespace fs = std::filesystem;

// The largest side: offscreen rendering takes about 200 bytes per pixel (3.3 GB and
// 25 s for four 4096x4096 figures on 2 cores; 8000x8000 needed 12 GB).
constexpr int kMaxFigureSide = 4096;

viz::ImageSize FigureCommandOptions::imageSize() const {
  int width = 0, height = 0;
  char tail = 0;
  if (std::sscanf(size.c_str(), "%dx%d%c", &width, &height, &tail) != 2 || width < 200 || height < 150 ||
      width > kMaxFigureSide || height > kMaxFigureSide)
    throw Error("--size " + size + ": expected WIDTHxHEIGHT in pixels, from 200x150 to " +
                std::to_string(kMaxFigureSide) + "x" + std::to_string(kMaxFigureSide));
  return {width, height};
}

plots::FigureSetOptions FigureCommandOptions::figureSetOptions() const {
  plots::FigureSetOptions o;
  o.map_scans = map_scans;
  o.map_voxel = map_voxel;
  if (pair_frame >= 0) o.pair_frame = static_cast<std::size_t>(pair_frame);
  return o;
}

OutputPolicy FigureCommandOptions::outputPolicy(const std::string& command) const {
  OutputPolicy policy{command, {ground_truth}, force};
  policy.inputs.insert(policy.inputs.end(), results.begin(), results.end());
  return policy;
}

void addFigureOptions(CLI::App* cmd, FigureCommandOptions& o, const std::string& default_out) {
  o.out = default_out;
  cmd->add_option("--gt", o.ground_truth,
                  "Ground truth: a recording (folder of any layout or ROS bag) or a KITTI/TUM file")
      ->required();
  addBagTopicOptions(cmd, o.bag_topics);
  cmd->add_option("--out", o.out, "Output folder (replaced atomically when lidarloc wrote it)")->capture_default_str();
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->add_option("--size", o.size, "Figure size WIDTHxHEIGHT in pixels, 200x150 to 4096x4096")->capture_default_str();
  cmd->add_option("--align", o.alignment,
                  "Alignment of the estimates before plotting and ATE: none, origin, se3 or sim3")
      ->check(CLI::IsMember({"none", "origin", "se3", "sim3"}))
      ->capture_default_str();
  cmd->add_option("--segments", o.segments,
                  "KITTI drift segment lengths in metres, comma-separated (default: 100,...,800 when the path is "
                  "long enough, else eight lengths that fit it)")
      ->delimiter(',')
      ->check(CLI::Range(1e-3, 1e7));
  cmd->add_option("--associate", o.association, "Association: auto, id, time or index")
      ->check(CLI::IsMember({"auto", "id", "time", "index"}))
      ->capture_default_str();
  cmd->add_option("--t-max-diff", o.max_time_difference, "Largest time difference for timestamp association [s]")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--pair", o.pair_frame,
                  "Source frame index (in the recording) of the scan-alignment figure; default: the middle")
      ->check(CLI::Range(0LL, 1000000000LL));
  cmd->add_option("--map-scans", o.map_scans, "Scans accumulated in each map figure")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000}))
      ->capture_default_str();
  cmd->add_option("--map-voxel", o.map_voxel, "Voxel size of the map figures [m]")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
}

FigureGroundTruth loadFigureGroundTruth(const FigureCommandOptions& o) {
  FigureGroundTruth reference;
  if (evaluation::isTrajectoryFile(o.ground_truth)) {
    reference.ground_truth = evaluation::loadGroundTruth(o.ground_truth);
  } else {
    reference.recording = Recording::open(o.ground_truth, o.bag_topics);
    reference.ground_truth = evaluation::groundTruthOf(*reference.recording);
  }
  return reference;
}

evaluation::Evaluation evaluateForFigures(const FigureCommandOptions& o, const evaluation::GroundTruth& gt) {
  evaluation::EvaluationOptions options;
  options.alignment = evaluation::parseAlignmentMode(o.alignment);
  options.association.mode = evaluation::parseAssociationMode(o.association);
  options.association.max_time_difference = o.max_time_difference;
  options.recording = o.bag_topics;
  if (o.segments.empty()) {
    const std::vector<double> d = evaluation::pathDistances(gt.trajectory.poses);
    options.drift.lengths = plots::driftLengthsFor(d.empty() ? 0.0 : d.back());
  } else {
    options.drift.lengths = o.segments;
  }
  const std::vector<fs::path> paths(o.results.begin(), o.results.end());
  return evaluation::evaluate(paths, gt, options);
}

std::vector<RenderedFigure> renderFigures(const std::vector<plots::FigureJob>& jobs, const fs::path& dir,
                                          viz::ImageSize size, std::string* backend_description) {
  viz::OffscreenRenderer renderer;
  if (backend_description) *backend_description = renderer.glInfo();
  std::vector<RenderedFigure> rendered;
  Progress progress("rendering figures", jobs.size(), "figures");
  for (const plots::FigureJob& job : jobs) {
    throwIfInterrupted();
    RenderedFigure figure{job.file, job.caption, viz::encodePng(renderer.render(job.build(), size))};
    writeFileAtomically(dir / job.file, figure.png);
    rendered.push_back(std::move(figure));
    progress.advance();
  }
  progress.finish();
  return rendered;
}

}  // namespace lidarloc::app
