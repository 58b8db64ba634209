#pragma once
// The figures of a sweep's summary, rendered by `lidarloc render --sweep DIR --out FIGURES`
// (lidarloc-full): the box plots, sensitivity curves and heat maps of plots/sweep_figures.h
// over the cells that finished, and the worst cell's path beside its reference.
#include <filesystem>

#include "viz/figure.h"

namespace CLI {
class App;
}

namespace lidarloc::app {

// The list of the figures, with their captions, beside them.
inline constexpr const char* kSummaryFigureIndex = "figures.json";

// Writes the figures of the sweep in `sweep_dir` into `out` (which exists), and
// figures.json: [{"file", "caption"}], empty when no cell has finished with metrics.
void renderSweepFigures(const std::filesystem::path& sweep_dir, const std::filesystem::path& out, viz::ImageSize size,
                        const CLI::App& simulate);

}  // namespace lidarloc::app
