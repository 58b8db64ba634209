#pragma once
// Layers of the viewer's live 3D view, built by the viz scene builder (the same code
// that draws the figures) and swapped in place when their data changes; the rest of
// the scene (the large map above all) is left as it is.
#include <vtkSmartPointer.h>

#include <vector>

#include "viz/figure.h"

class vtkActor;
class vtkRenderer;

namespace lidarloc::viewer {

class SceneLayer {
 public:
  explicit SceneLayer(vtkRenderer* renderer) : renderer_(renderer) {}
  ~SceneLayer();
  SceneLayer(const SceneLayer&) = delete;
  SceneLayer& operator=(const SceneLayer&) = delete;

  // Replaces the layer by the clouds, polylines and markers of panel, coloured by
  // its colour scale (camera, title and colour bar are not used).
  void set(const viz::ScenePanel& panel);
  void setVisible(bool visible);
  // Changes the point size of its clouds without rebuilding them [pixels].
  void setPointSize(float pixels);

 private:
  vtkRenderer* renderer_;
  std::vector<vtkSmartPointer<vtkActor>> actors_;
  bool visible_ = true;
};

}  // namespace lidarloc::viewer
