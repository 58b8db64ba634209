#pragma once
// 3D scene panels of figures (viz/figure.h: clouds, lines, markers, meshes, camera)
// built into VTK renderers, with their title and colour bar. Internal to viz/.
#include <vtkSmartPointer.h>

#include <optional>

#include "viz/figure.h"
#include "viz/overlay.h"

class vtkRenderer;

namespace lidarloc::viz {

// Room a scene panel keeps around its 3D view for the title (top) and colour bar
// (right), in pixels.
struct SceneInsets {
  int top = 0, right = 0;
};
SceneInsets sceneInsets(const ScenePanel& panel, double style);

// The title over a scene panel and its colour bar at the right, in a frame of
// frame pixels around a 3D view of content_height pixels below the title.
void addSceneDecorations(Overlay& overlay, const ScenePanel& panel, ImageSize frame, const SceneInsets& insets,
                         double style);

// The 3D content of a scene panel in a renderer of viewport pixels, its camera set, a
// scale bar in bird's-eye views; plot receives the bird's-eye region.
vtkSmartPointer<vtkRenderer> buildSceneContent(const ScenePanel& panel, ImageSize viewport, double style,
                                               std::optional<PlotArea>* plot);

}  // namespace lidarloc::viz
