#pragma once
// Charts of figures (viz/figure.h: axes, series, bars, colour-valued lines) built into
// a VTK renderer: axes with round ticks, grid, data clipped to the plot area, colour
// bar of values. Internal to viz/.
#include "viz/figure.h"

class vtkRenderer;

namespace lidarloc::viz {

// Where a chart's axes go in its viewport, and the ranges they show.
struct ChartGeometry {
  bool has_values = false, has_bar = false;
  std::pair<double, double> xr, yr;
  float left = 0, bottom = 0, width = 0, height = 0;
};

// min_left: a left margin to keep at least (so that stacked charts line up).
ChartGeometry chartGeometry(const ChartPanel& panel, ImageSize viewport, double style, float min_left);

// The chart in renderer, filling a viewport of viewport pixels; returns its axes'
// rectangle (pixels of the viewport, y from the top) and ranges.
PlotArea buildChart(vtkRenderer* renderer, const ChartPanel& panel, ImageSize viewport, double style, float min_left);

}  // namespace lidarloc::viz
