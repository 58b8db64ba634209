#include "viz/scenes.h"

#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "pipeline/common/error.h"
#include "viz/chart_builder.h"
#include "viz/overlay.h"
#include "viz/scene_builder.h"

namespace lidarloc::viz {
namespace {

std::vector<double> normalisedWeights(const std::vector<double>& weights, std::size_t n) {
  std::vector<double> w(n, 1.0);
  for (std::size_t i = 0; i < n && i < weights.size(); ++i) w[i] = std::max(0.0, weights[i]);
  const double sum = std::accumulate(w.begin(), w.end(), 0.0);
  for (double& v : w) v = sum > 0 ? v / sum : 1.0 / n;
  return w;
}

// The title, subtitle and legend strip; returns its height in pixels.
int buildHeader(Overlay& overlay, const Figure& figure, ImageSize window, double style) {
  const TextStyle title{kTitleFont, kText, true, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0};
  const TextStyle subtitle{kSubtitleFont, {0.3f, 0.3f, 0.3f}, false, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0};
  const TextStyle entry{kLegendFont, kText, false, VTK_TEXT_LEFT, VTK_TEXT_CENTERED, 0};
  float y = static_cast<float>(px(16, style));  // from the top, growing down
  if (!figure.title.empty()) {
    overlay.texts.push_back({window.width / 2.f, -y, figure.title, title});
    y += px(kTitleFont * 1.3, style);
  }
  if (!figure.subtitle.empty()) {
    overlay.texts.push_back({window.width / 2.f, -y, figure.subtitle, subtitle});
    y += px(kSubtitleFont * 1.4, style);
  }
  if (!figure.legend.empty()) {
    // Entries in rows, each row centred.
    const int swatch = px(46, style), gap = px(10, style), spacing = px(34, style);
    const int max_width = window.width - px(80, style);
    std::vector<std::vector<std::pair<const LegendEntry*, int>>> rows(1);
    int row_width = 0;
    for (const LegendEntry& e : figure.legend) {
      const int w = swatch + gap + textExtent(e.label, entry, style).first;
      if (!rows.back().empty() && row_width + spacing + w > max_width) {
        rows.emplace_back();
        row_width = 0;
      }
      row_width += (rows.back().empty() ? 0 : spacing) + w;
      rows.back().push_back({&e, w});
    }
    const int row_height = px(kLegendFont * 1.6, style);
    y += px(4, style);
    for (const auto& row : rows) {
      int total = 0;
      for (const auto& [e, w] : row) total += w;
      total += spacing * static_cast<int>(row.size() - 1);
      float x = (window.width - total) / 2.f;
      const float cy = -(y + row_height / 2.f);
      for (const auto& [e, w] : row) {
        if (e->line != LineStyle::None)
          overlay.lines.push_back({x, cy, x + swatch, cy, e->color, static_cast<float>(3.5 * style), e->line});
        if (e->marker != MarkerStyle::None)
          overlay.markers.push_back({x + swatch / 2.f, cy, e->marker, e->color, static_cast<float>(12 * style)});
        overlay.texts.push_back({x + swatch + gap, cy, e->label, entry});
        x += w + spacing;
      }
      y += row_height;
    }
  }
  return static_cast<int>(y + px(8, style));
}

vtkSmartPointer<vtkRenderer> buildPanel(const Panel& panel, ImageSize viewport, double style,
                                        std::optional<PlotArea>* plot, float min_left) {
  vtkSmartPointer<vtkRenderer> renderer;
  if (const auto* chart = std::get_if<ChartPanel>(&panel)) {
    renderer = vtkSmartPointer<vtkRenderer>::New();
    const PlotArea area = buildChart(renderer, *chart, viewport, style, min_left);
    if (plot) *plot = area;
  } else {
    // One renderer for the viewer: title and colour bar drawn over the 3D view.
    const auto& scene = std::get<ScenePanel>(panel);
    renderer = buildSceneContent(scene, viewport, style, plot);
    Overlay overlay;
    overlay.style = style;
    addSceneDecorations(overlay, scene, viewport, {}, style);
    addOverlay(renderer, std::move(overlay));
  }
  renderer->SetBackground(kBackground.r, kBackground.g, kBackground.b);
  return renderer;
}

}  // namespace

double styleScale(ImageSize size) { return std::min(size.width / 1600.0, size.height / 1000.0); }

void applyCamera(vtkRenderer* renderer, const Camera& spec, ImageSize viewport) {
  vtkCamera* camera = renderer->GetActiveCamera();
  double b[6];
  renderer->ComputeVisiblePropBounds(b);
  if (spec.bounds) {
    b[0] = spec.bounds->first.x(), b[1] = spec.bounds->second.x();
    b[2] = spec.bounds->first.y(), b[3] = spec.bounds->second.y();
    b[4] = spec.bounds->first.z(), b[5] = spec.bounds->second.z();
  }
  if (!(b[1] >= b[0])) b[0] = b[2] = b[4] = -1, b[1] = b[3] = b[5] = 1;
  const Eigen::Vector3d lo(b[0], b[2], b[4]), hi(b[1], b[3], b[5]);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double aspect = viewport.width / std::max(1.0, double(viewport.height));
  switch (spec.kind) {
    case Camera::Kind::BirdsEye: {
      const double half_w = 0.5 * (hi.x() - lo.x()), half_h = 0.5 * (hi.y() - lo.y());
      camera->ParallelProjectionOn();
      camera->SetFocalPoint(centre.x(), centre.y(), centre.z());
      camera->SetPosition(centre.x(), centre.y(), hi.z() + 1000);
      camera->SetViewUp(0, 1, 0);
      camera->SetParallelScale(std::max(1.0, 1.06 * std::max(half_h, half_w / aspect)));
      break;
    }
    case Camera::Kind::Perspective: {
      const double radius = std::max(1.0, 0.5 * (hi - lo).norm());
      const double azimuth = spec.azimuth_deg * M_PI / 180, elevation = spec.elevation_deg * M_PI / 180;
      const Eigen::Vector3d towards_camera(std::cos(elevation) * std::cos(azimuth),
                                           std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
      const double view_angle = 30;
      // Far enough that the bounding sphere fits the narrower of the two angles.
      const double half = view_angle * M_PI / 360 * std::min(1.0, aspect);
      const double distance = radius / std::sin(half) * 0.82;
      const Eigen::Vector3d eye = centre + towards_camera * distance;
      camera->ParallelProjectionOff();
      camera->SetViewAngle(view_angle);
      camera->SetFocalPoint(centre.x(), centre.y(), centre.z());
      camera->SetPosition(eye.x(), eye.y(), eye.z());
      camera->SetViewUp(0, 0, 1);
      break;
    }
    case Camera::Kind::Follow: {
      const Eigen::Vector3d forward(std::cos(spec.vehicle_heading), std::sin(spec.vehicle_heading), 0);
      const Eigen::Vector3d eye =
          spec.vehicle_position - forward * spec.follow_distance + Eigen::Vector3d::UnitZ() * spec.follow_height;
      const Eigen::Vector3d target = spec.vehicle_position + forward * 0.4 * spec.follow_distance;
      camera->ParallelProjectionOff();
      camera->SetViewAngle(50);
      camera->SetFocalPoint(target.x(), target.y(), target.z());
      camera->SetPosition(eye.x(), eye.y(), eye.z());
      camera->SetViewUp(0, 0, 1);
      break;
    }
  }
  renderer->ResetCameraClippingRange();
}

vtkSmartPointer<vtkRenderer> buildPanelRenderer(const Panel& panel, ImageSize viewport, double style,
                                                std::optional<PlotArea>* plot) {
  return buildPanel(panel, viewport, style, plot, 0);
}

FigureScene buildFigureScene(const Figure& figure, ImageSize window, double style) {
  if (figure.panels.empty()) throw Error("figure \"" + figure.title + "\" has no panels");
  FigureScene scene;
  // White under everything, including grid cells no panel fills.
  auto background = vtkSmartPointer<vtkRenderer>::New();
  background->SetBackground(kBackground.r, kBackground.g, kBackground.b);
  scene.renderers.push_back(background);
  Overlay header;
  header.style = style;
  const int header_height = std::min(window.height / 2, buildHeader(header, figure, window, style));
  // The header's texts were placed from the top edge; shift them into the strip.
  for (auto& t : header.texts) t.y += header_height;
  for (auto& l : header.lines) l.y1 += header_height, l.y2 += header_height;
  for (auto& m : header.markers) m.y += header_height;
  auto header_renderer = vtkSmartPointer<vtkRenderer>::New();
  header_renderer->SetViewport(0, 1 - double(header_height) / window.height, 1, 1);
  header_renderer->SetBackground(kBackground.r, kBackground.g, kBackground.b);
  addOverlay(header_renderer, std::move(header));
  scene.renderers.push_back(header_renderer);

  const int columns = std::max(1, std::min<int>(figure.columns, static_cast<int>(figure.panels.size())));
  const int rows = static_cast<int>((figure.panels.size() + columns - 1) / columns);
  const std::vector<double> widths = normalisedWeights(figure.column_weights, columns);
  const std::vector<double> heights = normalisedWeights(figure.row_weights, rows);
  const double body = 1 - double(header_height) / window.height;
  struct Cell {
    double x0, y0, x1, y1;
    ImageSize viewport;
  };
  std::vector<Cell> cells;
  // Charts of one column share their left margin, so that stacked axes line up.
  std::vector<float> column_left(columns, 0.f);
  for (std::size_t i = 0; i < figure.panels.size(); ++i) {
    const int row = static_cast<int>(i) / columns, column = static_cast<int>(i) % columns;
    Cell c;
    c.x0 = std::accumulate(widths.begin(), widths.begin() + column, 0.0);
    c.y1 = body * (1 - std::accumulate(heights.begin(), heights.begin() + row, 0.0));
    c.x1 = c.x0 + widths[column], c.y0 = c.y1 - body * heights[row];
    c.viewport = {std::max(1, static_cast<int>(std::lround((c.x1 - c.x0) * window.width))),
                  std::max(1, static_cast<int>(std::lround((c.y1 - c.y0) * window.height)))};
    if (const auto* chart = std::get_if<ChartPanel>(&figure.panels[i]))
      column_left[column] = std::max(column_left[column], chartGeometry(*chart, c.viewport, style, 0).left);
    cells.push_back(c);
  }
  for (std::size_t i = 0; i < figure.panels.size(); ++i) {
    const Cell& c = cells[i];
    PanelLayout placed;
    placed.viewport = {c.x0 * window.width, (1 - c.y1) * window.height, double(c.viewport.width),
                       double(c.viewport.height)};
    std::optional<PlotArea> plot;
    if (const auto* chart = std::get_if<ChartPanel>(&figure.panels[i])) {
      auto renderer = buildPanel(*chart, c.viewport, style, &plot, column_left[i % columns]);
      renderer->SetViewport(c.x0, c.y0, c.x1, c.y1);
      scene.renderers.push_back(renderer);
    } else {
      // A frame with the title and colour bar, then the 3D view in the room they leave.
      const auto& panel = std::get<ScenePanel>(figure.panels[i]);
      const SceneInsets insets = sceneInsets(panel, style);
      auto frame = vtkSmartPointer<vtkRenderer>::New();
      frame->SetViewport(c.x0, c.y0, c.x1, c.y1);
      frame->SetBackground(kBackground.r, kBackground.g, kBackground.b);
      Overlay overlay;
      overlay.style = style;
      addSceneDecorations(overlay, panel, c.viewport, insets, style);
      addOverlay(frame, std::move(overlay));
      scene.renderers.push_back(frame);
      const ImageSize content{std::max(1, c.viewport.width - insets.right),
                              std::max(1, c.viewport.height - insets.top)};
      auto renderer = buildSceneContent(panel, content, style, &plot);
      renderer->SetViewport(c.x0, c.y0, c.x0 + double(content.width) / window.width,
                            c.y0 + double(content.height) / window.height);
      scene.renderers.push_back(renderer);
      if (plot) plot->rect.y += insets.top;
    }
    // Into window pixels, y from the top.
    if (plot) {
      plot->rect.x += placed.viewport.x;
      plot->rect.y += placed.viewport.y;
      placed.plot = plot;
    }
    scene.layout.panels.push_back(placed);
  }
  return scene;
}

}  // namespace lidarloc::viz
