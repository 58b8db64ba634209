// lidarloc eval RESULTS... --gt GT: the thesis' per-axis errors, ATE/RPE and the KITTI
// drift of one or more estimates against one ground truth, as one comparison table.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/evaluation/evaluation.h"
#include "pipeline/evaluation/report.h"

namespace lidarloc::app {
namespace fs = std::filesystem;

void registerEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "eval",
      "Evaluate estimated trajectories against ground truth: the thesis' AM/MSE per axis, ATE, RPE, KITTI "
      "drift; prints the comparison table");
  static std::vector<std::string> results;
  static RecordingOptions bag_topics;
  static std::string ground_truth, alignment = "origin", delta_unit = "frames", association = "auto", out;
  static double delta = 1, max_time_difference = 0.01;
  static bool force = false;
  static std::vector<double> segments;
  cmd->add_option("RESULTS", results,
                  "`lidarloc run` output folders (every method in them), method folders, KITTI/TUM files, or "
                  "folders of thesis AAAAAA-BBBBBB.txt pair results")
      ->required();
  cmd->add_option("--gt", ground_truth,
                  "Ground truth: a recording (folder of any layout or ROS bag) or a KITTI/TUM file")
      ->required();
  addBagTopicOptions(cmd, bag_topics);
  cmd->add_option("--align", alignment,
                  "Alignment before AM/MSE, ATE and RPE: none, origin (first poses coincide), se3 (Umeyama), sim3 "
                  "(Umeyama with scale)")
      ->check(CLI::IsMember({"none", "origin", "se3", "sim3"}))
      ->capture_default_str();
  cmd->add_option("--delta", delta, "RPE delta")->check(CLI::Range(1e-6, 1e7))->capture_default_str();
  cmd->add_option("--delta-unit", delta_unit, "RPE delta unit: frames or m (of ground-truth path)")
      ->check(CLI::IsMember({"frames", "m"}))
      ->capture_default_str();
  cmd->add_option("--segments", segments,
                  "KITTI drift segment lengths in metres, comma-separated (default 100,200,...,800; shorter "
                  "recordings need shorter ones, e.g. 10,20,30,40,50)")
      ->delimiter(',')
      ->check(CLI::Range(1e-3, 1e7));
  cmd->add_option("--associate", association,
                  "Association: auto (frame id, else timestamp, else index), id, time or index")
      ->check(CLI::IsMember({"auto", "id", "time", "index"}))
      ->capture_default_str();
  cmd->add_option("--t-max-diff", max_time_difference, "Largest time difference for timestamp association [s]")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--out", out,
                  "Write metrics.json, metrics.csv, metrics.md and per-method errors and trajectories here "
                  "(replaced atomically when lidarloc wrote it); without it only the table is printed");
  cmd->add_flag("--force", force, kForceHelp);
  cmd->callback([] {
    evaluation::EvaluationOptions options;
    options.alignment = evaluation::parseAlignmentMode(alignment);
    options.rpe.delta = delta;
    options.rpe.unit = evaluation::parseDeltaUnit(delta_unit);
    if (!segments.empty()) options.drift.lengths = segments;
    options.association.mode = evaluation::parseAssociationMode(association);
    options.association.max_time_difference = max_time_difference;
    options.recording = bag_topics;
    const std::vector<fs::path> paths(results.begin(), results.end());
    OutputPolicy policy{"eval", paths, force};
    policy.inputs.push_back(ground_truth);
    if (!out.empty()) checkOutputTarget(out, policy);  // before the evaluation's work
    const evaluation::Evaluation e = evaluation::evaluate(paths, ground_truth, options);
    const std::string table = evaluation::metricsMarkdown(e);
    std::fwrite(table.data(), 1, table.size(), stdout);
    std::fflush(stdout);
    if (!out.empty()) {
      evaluation::writeEvaluation(e, out, policy);
      std::fprintf(stderr, "wrote %s (metrics.json, metrics.csv, metrics.md, %zu method folder%s)\n", out.c_str(),
                   e.methods.size(), e.methods.size() == 1 ? "" : "s");
    }
  });
}

}  // namespace lidarloc::app
