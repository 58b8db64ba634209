#include "app/sweep/summary_figures.h"

#include <CLI/CLI.hpp>
#include <cmath>

#include "app/figure_output.h"
#include "app/sweep/sweep_folder.h"
#include "pipeline/common/json_io.h"
#include "plots/sweep_figures.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
using namespace lidarloc::app::sweep_folder;

namespace {

// The cells of the plan as its figures see them, and the worst finished one (by ATE).
struct FigureCells {
  std::vector<plots::SweepCell> cells;
  std::optional<std::size_t> worst;  // index into the plan's cells
  std::string worst_id;
};

FigureCells figureCells(const fs::path& sweep_dir, const ExpandedPlan& plan) {
  FigureCells out;
  double worst_ate = -1;
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    const sweep::PlanMethod& method = plan.plan.methods[plan.cells[c].method];
    plots::SweepCell cell;
    cell.method = method.name;
    for (const auto& [name, value] : method.parameters.items()) {
      cell.parameter_set += (cell.parameter_set.empty() ? "" : " ") + name + "=" + sweep::valueText(value);
      if (value.is_number()) cell.parameters[name] = value.get<double>();
    }
    if (cell.parameter_set.empty()) cell.parameter_set = "defaults";
    const auto record = finishedCell(sweep_dir / "cells" / plan.cell_ids[c]);
    if (record && record->ok) {
      cell.ok = true;
      cell.ate_rmse_m = record->metrics.ate_rmse_m;
      cell.drift_t_percent = record->metrics.drift_t_percent;
      cell.hz = record->metrics.hz;
      if (std::isfinite(cell.ate_rmse_m) && cell.ate_rmse_m > worst_ate) {
        worst_ate = cell.ate_rmse_m;
        out.worst = c;
        out.worst_id = plan.cell_ids[c];
      }
    } else if (!record) {
      continue;  // not run: not part of the figures
    }
    out.cells.push_back(std::move(cell));
  }
  return out;
}

// The worst cell's path beside its reference: the path figure of its evaluation.
std::optional<plots::FigureJob> worstPathJob(const fs::path& sweep_dir, const ExpandedPlan& plan, std::size_t c,
                                             const std::string& id, std::optional<evaluation::Evaluation>& evaluated,
                                             std::optional<FigureGroundTruth>& reference) {
  const sweep::PlanRecording& recording = plan.plan.recordings[plan.cells[c].recording];
  FigureCommandOptions options;
  options.results = {(sweep_dir / "cells" / id / "results").string()};
  options.ground_truth =
      (recording.simulate.is_object() ? sweep_dir / "recordings" / plan.recording_ids[plan.cells[c].recording]
                                      : recording.path)
          .string();
  options.alignment = plan.plan.eval.align;
  options.segments = plan.plan.eval.segments;
  reference = loadFigureGroundTruth(options);
  evaluated = evaluateForFigures(options, reference->ground_truth);
  for (plots::FigureJob& job :
       plots::evaluationFigureJobs(*evaluated, reference->recordingOrNull(), options.figureSetOptions()))
    if (job.file == "01_path.png") {
      job.file = "worst_path.png";
      job.caption = "The worst cell (" + id + ", " + plan.plan.methods[plan.cells[c].method].name + " on " +
                    recording.label + "): its path beside the reference. " + job.caption;
      return job;
    }
  return std::nullopt;
}

}  // namespace

void renderSweepFigures(const fs::path& sweep_dir, const fs::path& out, viz::ImageSize size, const CLI::App& simulate) {
  const ExpandedPlan plan = savedPlan(sweep_dir, simulate);
  const FigureCells cells = figureCells(sweep_dir, plan);
  const std::size_t recordings = plan.plan.recordings.size();
  const std::string subtitle = std::to_string(cells.cells.size()) + " cells over " + std::to_string(recordings) +
                               " recordings, eval --align " + plan.plan.eval.align;
  std::vector<plots::FigureJob> jobs = plots::sweepFigureJobs(cells.cells, subtitle);
  std::optional<evaluation::Evaluation> evaluated;
  std::optional<FigureGroundTruth> reference;
  if (cells.worst)
    if (auto job = worstPathJob(sweep_dir, plan, *cells.worst, cells.worst_id, evaluated, reference))
      jobs.push_back(std::move(*job));
  nlohmann::json index = nlohmann::json::array();
  for (const RenderedFigure& figure : renderFigures(jobs, out, size))
    index.push_back({{"file", figure.file}, {"caption", figure.caption}});
  writeFileAtomically(out / kSummaryFigureIndex, dumpJson(index));
}

}  // namespace lidarloc::app
