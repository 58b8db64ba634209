// lidarloc report RESULTS... --gt RECORDING --out report/: a self-contained HTML report
// (metrics table, every figure embedded, run parameters, versions) and its Markdown
// twin, with the figures and the metrics files beside them.
#include <Eigen/Core>
#include <cstdio>
#include <optional>

#include "app/commands.h"
#include "app/figure_output.h"
#include "lidarloc/version.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/utc_time.h"
#include "pipeline/evaluation/report.h"
#include "pipeline/recording/recording.h"
#include "plots/report.h"
#include "viz/offscreen.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

// The command as it could be typed again.
std::string commandLine(const FigureCommandOptions& o) {
  std::string line = "lidarloc report";
  for (const std::string& r : o.results) line += " " + r;
  line += " --gt " + o.ground_truth + " --out " + o.out + " --size " + o.size + " --align " + o.alignment;
  if (!o.bag_topics.lidar_topic.empty()) line += " --lidar-topic " + o.bag_topics.lidar_topic;
  if (!o.bag_topics.gt_topic.empty()) line += " --gt-topic " + o.bag_topics.gt_topic;
  if (!o.bag_topics.gt_frames.empty()) line += " --gt-frames " + o.bag_topics.gt_frames;
  if (!o.segments.empty()) {
    line += " --segments ";
    for (std::size_t i = 0; i < o.segments.size(); ++i) line += (i ? "," : "") + std::to_string(o.segments[i]);
  }
  if (o.pair_frame >= 0) line += " --pair " + std::to_string(o.pair_frame);
  return line;
}

}  // namespace

fs::path writeReport(const FigureCommandOptions& o) {
  const viz::ImageSize size = o.imageSize();
  const OutputPolicy policy = o.outputPolicy("report");
  AtomicDirectory out(o.out, policy);
  const FigureGroundTruth reference = loadFigureGroundTruth(o);
  const evaluation::Evaluation evaluated = evaluateForFigures(o, reference.ground_truth);
  const auto jobs = plots::evaluationFigureJobs(evaluated, reference.recordingOrNull(), o.figureSetOptions());
  fs::create_directories(out.path() / "figures");
  std::string backend;
  const auto figures = renderFigures(jobs, out.path() / "figures", size, &backend);
  evaluation::writeEvaluation(evaluated, out.path() / "metrics", policy);

  plots::ReportInput input;
  input.evaluation = &evaluated;
  for (const auto& f : figures) input.figures.push_back({"figures/" + f.file, f.caption, f.png});
  input.versions = {{"lidarloc", kVersion},
                    {"VTK", viz::OffscreenRenderer::vtkVersion()},
                    {"render backend", backend},
                    {"Eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                                  std::to_string(EIGEN_MINOR_VERSION)},
                    {"compiler", __VERSION__}};
  input.command_line = commandLine(o);
  input.generated_at = utcTime("%Y-%m-%d %H:%M:%S UTC");
  input.metrics_folder = "metrics";
  const plots::ReportDocuments docs = plots::buildReport(input);
  writeFileAtomically(out.path() / "index.html", docs.html);
  writeFileAtomically(out.path() / "report.md", docs.markdown);
  out.commit();
  return out.target() / "index.html";
}

void registerReportCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("report", kReportDescription);
  static FigureCommandOptions options;
  cmd->add_option("RESULTS", options.results,
                  "`lidarloc run` output folders, method folders, KITTI/TUM files or thesis pair folders")
      ->required();
  addFigureOptions(cmd, options, "report");
  cmd->callback([] { std::printf("%s\n", writeReport(options).string().c_str()); });
}

}  // namespace lidarloc::app
