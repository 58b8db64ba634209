// lidarloc render [RESULTS...] --gt RECORDING --out FIGURES: the figures as PNG files,
// headless. Without RESULTS, the reference figures of the recording alone.
#include <cstdio>
#include <memory>
#include <optional>

#include "app/commands.h"
#include "app/figure_output.h"
#include "app/sweep/summary_figures.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/evaluation/evaluation.h"
#include "pipeline/recording/recording.h"

namespace lidarloc::app {
namespace fs = std::filesystem;

void registerRenderCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", kRenderDescription);
  static FigureCommandOptions options;
  cmd->add_option("RESULTS", options.results,
                  "`lidarloc run` output folders, method folders, KITTI/TUM files or thesis pair folders (none: the "
                  "recording's reference figures only)");
  addFigureOptions(cmd, options, "figures");
  // --gt is what every render but --sweep's needs.
  cmd->get_option("--gt")->required(false);
  static std::string sweep;
  cmd->add_option("--sweep", sweep,
                  "The figures of a `lidarloc sweep` folder over its finished cells (box plots, sensitivity curves, "
                  "heat maps, the worst cell's path); takes no RESULTS and no --gt");
  cmd->callback([&app] {
    const viz::ImageSize size = options.imageSize();
    if (!sweep.empty()) {
      if (!options.results.empty() || !options.ground_truth.empty())
        throw Error("render --sweep takes no RESULTS and no --gt: the sweep's cells are its results");
      AtomicDirectory out(options.out, OutputPolicy{"render", {}, options.force});
      renderSweepFigures(normalizedOutputPath(sweep), out.path(), size, *app.get_subcommand("simulate"));
      out.commit();
      std::printf("%s\n", out.target().c_str());
      return;
    }
    if (options.ground_truth.empty()) throw Error("render needs --gt RECORDING (or --sweep DIR)");
    AtomicDirectory out(options.out, options.outputPolicy("render"));
    std::vector<plots::FigureJob> jobs;
    std::optional<evaluation::Evaluation> evaluated;
    const FigureGroundTruth reference = loadFigureGroundTruth(options);
    if (options.results.empty()) {
      jobs = plots::referenceFigureJobs(reference.ground_truth);
    } else {
      evaluated = evaluateForFigures(options, reference.ground_truth);
      jobs = plots::evaluationFigureJobs(*evaluated, reference.recordingOrNull(), options.figureSetOptions());
    }
    const auto figures = renderFigures(jobs, out.path(), size);
    out.commit();
    for (const auto& f : figures) std::printf("%s\n", (out.target() / f.file).string().c_str());
  });
}

}  // namespace lidarloc::app
