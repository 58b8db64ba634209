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

class CloudActor {
 public:
  CloudActor();
  ~CloudActor();
  void addTo(vtkRenderer* renderer);
  // rgb: 3 bytes per point.
  void set(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint8_t>& rgb);
  void setPointSize(float pixels);
  void setVisible(bool visible);

 private:
  vtkNew<vtkActor> actor_;
  vtkNew<vtkPolyDataMapper> mapper_;
};

class PolylineActor {
 public:
  PolylineActor();
  ~PolylineActor();
  void addTo(vtkRenderer* renderer);
  void set(const std::vector<Eigen::Vector3d>& points, Rgb color, float width);
  void setVisible(bool visible);

 private:
  vtkNew<vtkActor> actor_;
  vtkNew<vtkPolyDataMapper> mapper_;
};

// Round markers of a fixed size on screen (current poses).
class MarkerActor {
 public:
  MarkerActor();
  ~MarkerActor();
  void addTo(vtkRenderer* renderer);
  void set(const std::vector<Eigen::Vector3d>& positions, Rgb color, float diameter_pixels);
  void setVisible(bool visible);

 private:
  vtkNew<vtkActor> actor_;
  vtkNew<vtkPolyDataMapper> mapper_;
};

}  // namespace lidarloc::viewer
