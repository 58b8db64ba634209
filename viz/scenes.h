#pragma once
// Builds VTK renderers from figure descriptions (viz/figure.h). No window, context or
// GL backend here: the headless backend (viz/offscreen.h) and the interactive viewer
// put these renderers into their own render windows.
#include <vtkSmartPointer.h>

#include <vector>

#include "viz/figure.h"

class vtkRenderer;

namespace lidarloc::viz {

// The multiplier of fonts, line widths and point sizes for an output size: 1 at
// 1600x1000, so that a figure looks the same at any size.
double styleScale(ImageSize size);

struct FigureScene {
  // A white background, the title and legend strip, and the panels' renderers
  // (one per chart, a frame and a 3D view per scene), viewports set.
  std::vector<vtkSmartPointer<vtkRenderer>> renderers;
  FigureLayout layout;  // in pixels of the window
};

// Lays a figure out in a window of window pixels. style multiplies fonts, line
// widths and point sizes (styleScale of the output size, times any supersampling).
FigureScene buildFigureScene(const Figure& figure, ImageSize window, double style);

// One panel in a renderer of its own that fills a viewport of viewport pixels (the
// viewer's 3D view and plot panes). plot, when given, receives the chart's axes (or
// the bird's-eye region) in pixels of the viewport, y from the top.
vtkSmartPointer<vtkRenderer> buildPanelRenderer(const Panel& panel, ImageSize viewport, double style,
                                                std::optional<PlotArea>* plot = nullptr);

// Points the camera of a renderer holding a 3D panel, fitting what it shows into a
// viewport of viewport pixels (the viewer calls it again on resize or a new pose).
void applyCamera(vtkRenderer* renderer, const Camera& camera, ImageSize viewport);

}  // namespace lidarloc::viz
