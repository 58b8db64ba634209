// lidarloc render [RESULTS...] --gt RECORDING --out FIGURES: the figures as PNG files,
// headless. Without RESULTS, the reference figures of the recording alone.
#include <cstdio>
#include <memory>
#include <optional>

#include "app/commands.h"
#include "app/figure_output.h"
#include "pipeline/common/atomic_output.h"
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
  cmd->callback([] {
    const viz::ImageSize size = options.imageSize();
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
