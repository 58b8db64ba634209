#include "viz/scene_builder.h"

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkFloatArray.h>
#include <vtkIdTypeArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataNormals.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>

#include "viz/palette.h"
#include "viz/scenes.h"

namespace lidarloc::viz {
namespace {

void setColor(vtkProperty* p, const Color& c) { p->SetColor(c.r, c.g, c.b); }

vtkSmartPointer<vtkPolyData> pointsPolyData(const std::vector<Eigen::Vector3f>& points) {
  const auto n = static_cast<vtkIdType>(points.size());
  auto coords = vtkSmartPointer<vtkFloatArray>::New();
  coords->SetNumberOfComponents(3);
  coords->SetNumberOfTuples(n);
  float* dst = coords->GetPointer(0);
  for (vtkIdType i = 0; i < n; ++i) std::copy_n(points[i].data(), 3, dst + 3 * i);
  auto vtk_points = vtkSmartPointer<vtkPoints>::New();
  vtk_points->SetData(coords);
  auto offsets = vtkSmartPointer<vtkIdTypeArray>::New();
  auto connectivity = vtkSmartPointer<vtkIdTypeArray>::New();
  offsets->SetNumberOfValues(n + 1);
  connectivity->SetNumberOfValues(n);
  for (vtkIdType i = 0; i <= n; ++i) offsets->SetValue(i, i);
  for (vtkIdType i = 0; i < n; ++i) connectivity->SetValue(i, i);
  auto verts = vtkSmartPointer<vtkCellArray>::New();
  verts->SetData(offsets, connectivity);
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(vtk_points);
  poly->SetVerts(verts);
  return poly;
}

const std::vector<float>* scalarsOf(const CloudLayer& cloud, std::vector<float>& heights) {
  switch (cloud.coloring) {
    case CloudColoring::Height:
      heights.resize(cloud.points.size());
      for (std::size_t i = 0; i < cloud.points.size(); ++i) heights[i] = cloud.points[i].z();
      return &heights;
    case CloudColoring::Intensity:
      return &cloud.intensity;
    case CloudColoring::Values:
      return &cloud.values;
    case CloudColoring::Fixed:
      break;
  }
  return nullptr;
}

// The colour scale every non-fixed cloud of the panel uses, and its range.
std::optional<std::pair<ColorScale, std::pair<double, double>>> sceneColorScale(const ScenePanel& panel) {
  const CloudLayer* first = nullptr;
  std::vector<float> all;
  for (const CloudLayer& c : panel.clouds) {
    if (c.coloring == CloudColoring::Fixed) continue;
    if (!first) first = &c;
    std::vector<float> heights;
    if (const auto* v = scalarsOf(c, heights)) all.insert(all.end(), v->begin(), v->end());
  }
  if (!first) return std::nullopt;
  ColorScale scale;
  if (panel.color_scale) {
    scale = *panel.color_scale;
  } else {
    scale.label = first->coloring == CloudColoring::Height      ? "height [m]"
                  : first->coloring == CloudColoring::Intensity ? "intensity"
                                                                : "value";
  }
  const auto range = scale.range ? *scale.range : percentileRange(std::move(all), 0.02, 0.98);
  return std::make_pair(scale, range);
}

void addCloud(vtkRenderer* renderer, const CloudLayer& cloud,
              const std::optional<std::pair<ColorScale, std::pair<double, double>>>& scale, double style) {
  if (cloud.points.empty()) return;
  auto poly = pointsPolyData(cloud.points);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(poly);
  auto actor = vtkSmartPointer<vtkActor>::New();
  std::vector<float> heights;
  const std::vector<float>* scalars = scalarsOf(cloud, heights);
  if (scalars && scale && scalars->size() == cloud.points.size()) {
    auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
    colors->SetName("colors");
    colors->SetNumberOfComponents(3);
    colors->SetNumberOfTuples(static_cast<vtkIdType>(cloud.points.size()));
    unsigned char* dst = colors->GetPointer(0);
    const auto [lo, hi] = scale->second;
    // A table of the map saves a colour interpolation per point.
    constexpr int kLevels = 256;
    std::vector<Color> table(kLevels);
    for (int i = 0; i < kLevels; ++i) table[i] = mapColor(scale->first.map, i / double(kLevels - 1));
    const double to_level = (kLevels - 1) / (hi - lo);
    for (std::size_t i = 0; i < scalars->size(); ++i) {
      const double level = std::clamp(((*scalars)[i] - lo) * to_level, 0.0, double(kLevels - 1));
      const Color& c = table[static_cast<int>(level + 0.5)];
      dst[3 * i] = static_cast<unsigned char>(c.r * 255 + 0.5f);
      dst[3 * i + 1] = static_cast<unsigned char>(c.g * 255 + 0.5f);
      dst[3 * i + 2] = static_cast<unsigned char>(c.b * 255 + 0.5f);
    }
    poly->GetPointData()->SetScalars(colors);
    mapper->SetColorModeToDirectScalars();
    mapper->SetScalarModeToUsePointData();
    mapper->ScalarVisibilityOn();
  } else {
    mapper->ScalarVisibilityOff();
    setColor(actor->GetProperty(), cloud.color);
  }
  actor->SetMapper(mapper);
  actor->GetProperty()->SetPointSize(static_cast<float>(cloud.point_size * style));
  actor->GetProperty()->SetLighting(false);
  actor->GetProperty()->SetOpacity(cloud.opacity);
  renderer->AddActor(actor);
}

void addPolyline(vtkRenderer* renderer, const PolylineLayer& line, double style) {
  if (line.points.size() < 2) return;
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  cells->InsertNextCell(static_cast<vtkIdType>(line.points.size()));
  for (const auto& p : line.points) cells->InsertCellPoint(points->InsertNextPoint(p.data()));
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetLines(cells);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(poly);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  setColor(actor->GetProperty(), line.color);
  actor->GetProperty()->SetLineWidth(static_cast<float>(line.width * style));
  actor->GetProperty()->SetRenderLinesAsTubes(true);
  actor->GetProperty()->SetLighting(false);
  renderer->AddActor(actor);
}

void addMarkers(vtkRenderer* renderer, const MarkerLayer& markers, double style) {
  if (markers.positions.empty()) return;
  std::vector<Eigen::Vector3f> points;
  for (const auto& p : markers.positions) points.push_back(p.cast<float>());
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(pointsPolyData(points));
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  setColor(actor->GetProperty(), markers.color);
  actor->GetProperty()->SetPointSize(static_cast<float>(markers.size * style));
  actor->GetProperty()->SetRenderPointsAsSpheres(true);
  actor->GetProperty()->SetAmbient(0.35);
  actor->GetProperty()->SetDiffuse(0.75);
  renderer->AddActor(actor);
}

void addMesh(vtkRenderer* renderer, const MeshLayer& mesh) {
  if (mesh.triangles.empty()) return;
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToFloat();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    points->SetPoint(static_cast<vtkIdType>(i), mesh.vertices[i].x(), mesh.vertices[i].y(), mesh.vertices[i].z());
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colors->SetNumberOfComponents(3);
  colors->SetName("colors");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const vtkIdType ids[3] = {tri.x(), tri.y(), tri.z()};
    cells->InsertNextCell(3, ids);
    const Color c = t < mesh.triangle_colors.size() ? mesh.triangle_colors[t] : Color{0.7f, 0.7f, 0.7f};
    const unsigned char rgb[3] = {static_cast<unsigned char>(c.r * 255 + 0.5f),
                                  static_cast<unsigned char>(c.g * 255 + 0.5f),
                                  static_cast<unsigned char>(c.b * 255 + 0.5f)};
    colors->InsertNextTypedTuple(rgb);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(cells);
  poly->GetCellData()->SetScalars(colors);
  // Flat shading per face so that walls and roofs read as solids.
  auto normals = vtkSmartPointer<vtkPolyDataNormals>::New();
  normals->SetInputData(poly);
  normals->ComputeCellNormalsOn();
  normals->ComputePointNormalsOff();
  normals->SplittingOff();
  normals->ConsistencyOff();
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputConnection(normals->GetOutputPort());
  mapper->SetColorModeToDirectScalars();
  mapper->SetScalarModeToUseCellData();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetOpacity(mesh.opacity);
  actor->GetProperty()->SetAmbient(0.45);
  actor->GetProperty()->SetDiffuse(0.6);
  renderer->AddActor(actor);
}

}  // namespace

SceneInsets sceneInsets(const ScenePanel& panel, double style) {
  SceneInsets insets;
  if (!panel.title.empty()) insets.top = px(kPanelTitleFont + 26, style);
  if (sceneColorScale(panel)) insets.right = px(150, style);
  return insets;
}

void addSceneDecorations(Overlay& overlay, const ScenePanel& panel, ImageSize frame, const SceneInsets& insets,
                         double style) {
  const int content_width = frame.width - insets.right, content_height = frame.height - insets.top;
  if (!panel.title.empty())
    overlay.texts.push_back({content_width / 2.f,
                             float(frame.height - px(12, style)),
                             panel.title,
                             {kPanelTitleFont, kText, true, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0}});
  if (const auto scale = sceneColorScale(panel)) {
    const float height = content_height * 0.7f;
    addColorBar(overlay, scale->first, scale->second, content_width + px(14, style), (content_height - height) / 2,
                px(22, style), height, style);
  }
}

vtkSmartPointer<vtkRenderer> buildSceneContent(const ScenePanel& panel, ImageSize viewport, double style,
                                               std::optional<PlotArea>* plot) {
  auto renderer = vtkSmartPointer<vtkRenderer>::New();
  const auto scale = sceneColorScale(panel);
  for (const MeshLayer& m : panel.meshes) addMesh(renderer, m);
  for (const CloudLayer& c : panel.clouds) addCloud(renderer, c, scale, style);
  for (const PolylineLayer& l : panel.polylines) addPolyline(renderer, l, style);
  for (const MarkerLayer& m : panel.markers) addMarkers(renderer, m, style);
  applyCamera(renderer, panel.camera, viewport);
  vtkCamera* camera = renderer->GetActiveCamera();
  if (panel.camera.kind == Camera::Kind::BirdsEye && camera->GetParallelProjection()) {
    const double half_h = camera->GetParallelScale(), half_w = half_h * viewport.width / viewport.height;
    const double* focus = camera->GetFocalPoint();
    if (plot)
      *plot = PlotArea{{0, 0, double(viewport.width), double(viewport.height)},
                       focus[0] - half_w,
                       focus[0] + half_w,
                       focus[1] - half_h,
                       focus[1] + half_h};
    if (panel.scale_bar) {
      Overlay overlay;
      overlay.style = style;
      addScaleBar(overlay, 2 * half_h / viewport.height, viewport, style);
      addOverlay(renderer, std::move(overlay));
    }
  }
  renderer->SetBackground(kBackground.r, kBackground.g, kBackground.b);
  return renderer;
}
}  // namespace lidarloc::viz
