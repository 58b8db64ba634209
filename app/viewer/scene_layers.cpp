#include "app/viewer/scene_layers.h"

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

namespace lidarloc::viewer {
namespace {

vtkSmartPointer<vtkPolyData> pointsOnly(vtkPoints* points) {
  vtkNew<vtkCellArray> verts;
  const vtkIdType n = points->GetNumberOfPoints();
  verts->AllocateExact(n, n);
  for (vtkIdType i = 0; i < n; ++i) verts->InsertNextCell(1, &i);
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetVerts(verts);
  return poly;
}

void setFixedColor(vtkActor* actor, Rgb c) {
  actor->GetProperty()->SetColor(c.r, c.g, c.b);
  actor->GetProperty()->SetLighting(false);
}

}  // namespace

// ---- layers ----------------------------------------------------------------------

LayerActor::LayerActor() { actor_->SetMapper(mapper_); }
LayerActor::~LayerActor() = default;
void LayerActor::addTo(vtkRenderer* renderer) { renderer->AddActor(actor_); }
void LayerActor::setVisible(bool visible) { actor_->SetVisibility(visible); }

CloudActor::CloudActor() {
  actor_->GetProperty()->SetLighting(false);
  mapper_->SetScalarModeToUsePointData();
  mapper_->SetColorModeToDirectScalars();
}

void CloudActor::set(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint8_t>& rgb) {
  vtkNew<vtkPoints> vtk_points;
  vtk_points->SetDataTypeToFloat();
  vtk_points->SetNumberOfPoints(static_cast<vtkIdType>(points.size()));
  if (!points.empty())
    std::memcpy(vtkFloatArray::SafeDownCast(vtk_points->GetData())->GetPointer(0), points.data(),
                points.size() * sizeof(Eigen::Vector3f));
  vtkSmartPointer<vtkPolyData> poly = pointsOnly(vtk_points);
  vtkNew<vtkUnsignedCharArray> colors;
  colors->SetNumberOfComponents(3);
  colors->SetNumberOfTuples(static_cast<vtkIdType>(points.size()));
  if (!rgb.empty()) std::memcpy(colors->GetPointer(0), rgb.data(), rgb.size());
  poly->GetPointData()->SetScalars(colors);
  mapper_->SetInputData(poly);
}

void CloudActor::setPointSize(float pixels) { actor_->GetProperty()->SetPointSize(pixels); }

void PolylineActor::set(const std::vector<Eigen::Vector3d>& points, Rgb color, float width) {
  vtkNew<vtkPoints> vtk_points;
  for (const auto& p : points) vtk_points->InsertNextPoint(p.x(), p.y(), p.z());
  vtkNew<vtkCellArray> lines;
  if (points.size() > 1) {
    lines->InsertNextCell(static_cast<vtkIdType>(points.size()));
    for (vtkIdType i = 0; i < static_cast<vtkIdType>(points.size()); ++i) lines->InsertCellPoint(i);
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(vtk_points);
  poly->SetLines(lines);
  mapper_->SetInputData(poly);
  mapper_->ScalarVisibilityOff();
  setFixedColor(actor_, color);
  actor_->GetProperty()->SetLineWidth(width);
  // Core profiles draw 1-pixel lines only; VTK's tube impostors keep the width.
  actor_->GetProperty()->RenderLinesAsTubesOn();
}

void MarkerActor::set(const std::vector<Eigen::Vector3d>& positions, Rgb color, float diameter_pixels) {
  vtkNew<vtkPoints> vtk_points;
  for (const auto& p : positions) vtk_points->InsertNextPoint(p.x(), p.y(), p.z());
  mapper_->SetInputData(pointsOnly(vtk_points));
  mapper_->ScalarVisibilityOff();
  actor_->GetProperty()->SetColor(color.r, color.g, color.b);
  actor_->GetProperty()->SetPointSize(diameter_pixels);
  actor_->GetProperty()->RenderPointsAsSpheresOn();
}

}  // namespace lidarloc::viewer
