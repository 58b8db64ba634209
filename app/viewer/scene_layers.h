#pragma once
// The viewer's 3D layers as persistent VTK actors whose data is replaced in place
// when the frame changes (rebuilding renderers every frame would stall on large maps).
#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include <vtkNew.h>

#include "app/viewer/palette.h"

class vtkActor;
class vtkPolyDataMapper;
class vtkRenderer;

namespace lidarloc::viewer {

// One actor and its mapper, added to a renderer once; subclasses replace the data.
class LayerActor {
 public:
  LayerActor();
  ~LayerActor();
  LayerActor(const LayerActor&) = delete;
  LayerActor& operator=(const LayerActor&) = delete;
  void addTo(vtkRenderer* renderer);
  void setVisible(bool visible);

 protected:
  vtkNew<vtkActor> actor_;
  vtkNew<vtkPolyDataMapper> mapper_;
};

class CloudActor : public LayerActor {
 public:
  CloudActor();
  // rgb: 3 bytes per point.
  void set(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint8_t>& rgb);
  void setPointSize(float pixels);
};

class PolylineActor : public LayerActor {
 public:
  void set(const std::vector<Eigen::Vector3d>& points, Rgb color, float width);
};

// Round markers of a fixed size on screen (current poses).
class MarkerActor : public LayerActor {
 public:
  void set(const std::vector<Eigen::Vector3d>& positions, Rgb color, float diameter_pixels);
};

}  // namespace lidarloc::viewer
