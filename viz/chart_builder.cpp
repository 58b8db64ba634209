#include "viz/chart_builder.h"

#include <vtkAxis.h>
#include <vtkContextActor.h>
#include <vtkContextScene.h>
#include <vtkDoubleArray.h>
#include <vtkPen.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "viz/overlay.h"
#include "viz/palette.h"

namespace lidarloc::viz {
namespace {

std::pair<double, double> dataRange(const std::vector<Series>& series, bool use_x) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Series& s : series)
    for (double v : use_x ? s.x : s.y)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (!std::isfinite(lo)) return {0, 1};
  return {lo, hi};
}

std::pair<double, double> padded(std::pair<double, double> r, double fraction) {
  double span = r.second - r.first;
  if (!(span > 0)) span = std::max(1e-3, std::abs(r.first) * 0.1);
  const double mid = 0.5 * (r.first + r.second);
  return {mid - 0.5 * span * (1 + 2 * fraction), mid + 0.5 * span * (1 + 2 * fraction)};
}

void setFont(vtkTextProperty* p, double size, double style) {
  setFontFace(p, false);
  p->SetFontSize(px(size, style));
  p->SetColor(kText.r, kText.g, kText.b);
  p->SetShadow(false);
}

// Tick positions and labels: the axis' category ticks, or round values about every
// `spacing` pixels.
std::pair<std::vector<double>, std::vector<std::string>> tickLabels(const Axis& spec, std::pair<double, double> range,
                                                                    double pixels, double spacing, double style) {
  std::pair<std::vector<double>, std::vector<std::string>> ticks;
  if (!spec.ticks.empty()) {
    for (const auto& [position, text] : spec.ticks) {
      ticks.first.push_back(position);
      ticks.second.push_back(text);
    }
    return ticks;
  }
  const double step = niceStep(range.second - range.first, std::max(4, static_cast<int>(pixels / (spacing * style))));
  for (double v = std::ceil(range.first / step - 1e-9) * step; v <= range.second + 1e-9 * step; v += step) {
    ticks.first.push_back(v);
    ticks.second.push_back(formatTick(v, step));
  }
  return ticks;
}

// A fixed range with our ticks, whose positions it returns; the axis title is drawn
// by the caller.
std::vector<double> styleAxis(vtkAxis* axis, const Axis& spec, std::pair<double, double> range, double pixels,
                              double spacing, double style) {
  axis->SetTitle("");
  axis->SetTitleVisible(false);
  setFont(axis->GetLabelProperties(), kTickFont, style);
  axis->GetPen()->SetColorF(kAxis.r, kAxis.g, kAxis.b);
  axis->GetPen()->SetWidth(static_cast<float>(1.5 * style));
  axis->SetTickLength(static_cast<float>(6 * style));
  axis->SetLabelOffset(static_cast<float>(7 * style));
  axis->SetBehavior(vtkAxis::FIXED);
  axis->SetRange(range.first, range.second);
  const auto [values, texts] = tickLabels(spec, range, pixels, spacing, style);
  auto positions = vtkSmartPointer<vtkDoubleArray>::New();
  auto labels = vtkSmartPointer<vtkStringArray>::New();
  for (double v : values) positions->InsertNextValue(v);
  for (const std::string& t : texts) labels->InsertNextValue(t);
  axis->SetCustomTickPositions(positions, labels);
  return values;
}

std::pair<double, double> valueRange(const ChartPanel& panel) {
  if (panel.color_scale && panel.color_scale->range) return *panel.color_scale->range;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Series& s : panel.series)
    for (double v : s.values)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (!std::isfinite(lo)) return {0, 1};
  if (!(hi > lo)) hi = lo + 1e-3;
  return {lo, hi};
}

}  // namespace

ChartGeometry chartGeometry(const ChartPanel& panel, ImageSize viewport, double style, float min_left) {
  ChartGeometry g;
  g.has_values =
      std::any_of(panel.series.begin(), panel.series.end(), [](const Series& s) { return !s.values.empty(); });
  g.has_bar = std::any_of(panel.series.begin(), panel.series.end(),
                          [](const Series& s) { return s.kind == Series::Kind::Bars; });
  auto& xr = g.xr;
  auto& yr = g.yr;
  xr = panel.x_axis.range ? *panel.x_axis.range : dataRange(panel.series, true);
  yr = panel.y_axis.range ? *panel.y_axis.range : dataRange(panel.series, false);
  if (!panel.x_axis.range) xr = padded(xr, g.has_bar ? 0.0 : 0.015);
  if (!panel.y_axis.range) yr = padded(yr, 0.05);
  if (g.has_bar && !panel.x_axis.range) xr = {xr.first - 0.6, xr.second + 0.6};
  if (g.has_bar && !panel.y_axis.range) yr = {std::min(0.0, yr.first), yr.second * 1.12};

  // The rectangle of the axes, in pixels of the viewport; titles and ticks go around
  // it. The left margin fits the widest y tick label.
  g.bottom = px(84, style);
  const float top = px(panel.title.empty() ? 20 : 50, style);
  const float right = px(g.has_values ? 175 : 30, style);
  g.height = std::max(10.f, viewport.height - g.bottom - top);
  int widest_y_tick = 0;
  for (const std::string& t : tickLabels(panel.y_axis, yr, g.height, kYTickSpacing, style).second)
    widest_y_tick = std::max(widest_y_tick, textExtent(t, TextStyle{kTickFont}, style).first);
  g.left = std::max(min_left, static_cast<float>(widest_y_tick + px(22 + kAxisTitleFont + 18, style)));
  g.width = std::max(10.f, viewport.width - g.left - right);
  if (panel.equal_aspect) {
    // The same metres per pixel on both axes, centred on the data.
    const double mpp = std::max((xr.second - xr.first) / g.width, (yr.second - yr.first) / g.height);
    const double cx = 0.5 * (xr.first + xr.second), cy = 0.5 * (yr.first + yr.second);
    xr = {cx - 0.5 * mpp * g.width, cx + 0.5 * mpp * g.width};
    yr = {cy - 0.5 * mpp * g.height, cy + 0.5 * mpp * g.height};
  }
  return g;
}

PlotArea buildChart(vtkRenderer* renderer, const ChartPanel& panel, ImageSize viewport, double style, float min_left) {
  const ChartGeometry g = chartGeometry(panel, viewport, style, min_left);
  const auto [xr, yr] = std::make_pair(g.xr, g.yr);
  const float left = g.left, bottom = g.bottom, width = g.width, height = g.height;
  const bool has_values = g.has_values, has_bar = g.has_bar;
  const int widest_y_tick = static_cast<int>(left - px(22 + kAxisTitleFont + 18, style));

  // Axes as context items of their own, grid lines at their ticks; the data is drawn
  // by us (vtkChartXY draws nothing without plots of its own, and its plot transform
  // was seen a few pixels off what its axes show).
  auto x_axis = vtkSmartPointer<vtkAxis>::New();
  x_axis->SetPosition(vtkAxis::BOTTOM);
  x_axis->SetPoint1(left, bottom);
  x_axis->SetPoint2(left + width, bottom);
  const std::vector<double> x_ticks = styleAxis(x_axis, panel.x_axis, xr, width, kXTickSpacing, style);
  auto y_axis = vtkSmartPointer<vtkAxis>::New();
  y_axis->SetPosition(vtkAxis::LEFT);
  y_axis->SetPoint1(left, bottom);
  y_axis->SetPoint2(left, bottom + height);
  const std::vector<double> y_ticks = styleAxis(y_axis, panel.y_axis, yr, height, kYTickSpacing, style);
  Overlay grid;
  const auto grid_width = static_cast<float>(style);
  if (!has_bar)
    for (double t : x_ticks) {
      const float x = left + static_cast<float>((t - xr.first) / (xr.second - xr.first)) * width;
      grid.lines.push_back({x, bottom, x, bottom + height, kGrid, grid_width});
    }
  for (double t : y_ticks) {
    const float y = bottom + static_cast<float>((t - yr.first) / (yr.second - yr.first)) * height;
    grid.lines.push_back({left, y, left + width, y, kGrid, grid_width});
  }

  // Titles drawn by us, placed from the tick labels' actual size.
  Overlay overlay;
  overlay.style = style;
  const int tick_height = textExtent("0", TextStyle{kTickFont}, style).second;
  if (!panel.title.empty())
    overlay.texts.push_back({left + width / 2,
                             viewport.height - static_cast<float>(px(12, style)),
                             panel.title,
                             {kPanelTitleFont, kText, true, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0}});
  overlay.texts.push_back({left + width / 2,
                           bottom - px(16, style) - tick_height,
                           panel.x_axis.label,
                           {kAxisTitleFont, kText, false, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0}});
  overlay.texts.push_back({left - px(16, style) - widest_y_tick,
                           bottom + height / 2,
                           panel.y_axis.label,
                           {kAxisTitleFont, kText, false, VTK_TEXT_CENTERED, VTK_TEXT_BOTTOM, 90}});

  const std::pair<double, double> vr = valueRange(panel);
  const ColorMap map = panel.color_scale ? panel.color_scale->map : ColorMap::Viridis;
  // Pixel position in the viewport (y up) of a data point, for what we draw ourselves.
  const auto to_viewport = [&](double x, double y) {
    return Eigen::Vector2f(left + static_cast<float>((x - xr.first) / (xr.second - xr.first)) * width,
                           bottom + static_cast<float>((y - yr.first) / (yr.second - yr.first)) * height);
  };
  // The series, clipped to the axes: exactly where PlotArea says, in any colours.
  Overlay data;
  data.clip = std::array<int, 4>{static_cast<int>(left), static_cast<int>(bottom), static_cast<int>(std::ceil(width)),
                                 static_cast<int>(std::ceil(height))};
  for (const Series& s : panel.series) {
    if (s.kind == Series::Kind::Bars) {
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        const Eigen::Vector2f a = to_viewport(s.x[i] - 0.5 * s.width, std::min(0.0, s.y[i]));
        const Eigen::Vector2f b = to_viewport(s.x[i] + 0.5 * s.width, std::max(0.0, s.y[i]));
        data.rects.push_back({a.x(), a.y(), b.x() - a.x(), b.y() - a.y(), s.color});
      }
      continue;
    }
    Overlay::Polyline line;
    line.color = s.color;
    line.width = static_cast<float>(s.width * style);
    line.style = s.line;
    line.marker = s.marker;
    line.marker_size = static_cast<float>(s.marker_size * style);
    const bool coloured = !s.values.empty();
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const Eigen::Vector2f p = to_viewport(s.x[i], s.y[i]);
      line.xy.push_back(p.x());
      line.xy.push_back(p.y());
      if (coloured) {
        const Color c =
            mapColor(map, ((i < s.values.size() ? s.values[i] : vr.first) - vr.first) / (vr.second - vr.first));
        for (float v : {c.r, c.g, c.b, 1.f}) line.rgba.push_back(static_cast<unsigned char>(v * 255 + 0.5f));
      }
    }
    data.polylines.push_back(std::move(line));
  }

  if (has_values) {
    ColorScale scale = panel.color_scale ? *panel.color_scale : ColorScale{};
    addColorBar(overlay, scale, vr, left + width + px(28, style), bottom, px(24, style), height, style);
  }
  // Value labels over the bars, one per bar in series order.
  std::size_t next_label = 0;
  TextStyle bar_label;
  bar_label.horizontal = VTK_TEXT_CENTERED;
  for (const Series& s : panel.series) {
    if (s.kind != Series::Kind::Bars) continue;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size() && next_label < panel.bar_labels.size(); ++i) {
      const Eigen::Vector2f top_centre = to_viewport(s.x[i], std::max(0.0, s.y[i]));
      overlay.texts.push_back(
          {top_centre.x(), top_centre.y() + px(6, style), panel.bar_labels[next_label++], bar_label});
    }
  }
  // Notes in the plot's top left corner, a line each, over a white box that keeps them
  // readable above the data.
  TextStyle note;
  note.color = {0.75f, 0.1f, 0.1f};
  note.vertical = VTK_TEXT_TOP;
  float note_top = bottom + height - px(8, style);
  for (const std::string& text : panel.notes) {
    const auto [w, h] = textExtent(text, note, style);
    overlay.rects.push_back({left + px(4, style), note_top - h - px(3, style), static_cast<float>(w + px(12, style)),
                             static_cast<float>(h + px(6, style)), Color{1, 1, 1}});
    overlay.texts.push_back({left + px(10, style), note_top, text, note});
    note_top -= static_cast<float>(h + px(8, style));
  }
  // Painted in this order: grid, axes, data, titles and labels.
  auto actor = vtkSmartPointer<vtkContextActor>::New();
  addOverlayItem(actor->GetScene(), std::move(grid));
  actor->GetScene()->AddItem(x_axis);
  actor->GetScene()->AddItem(y_axis);
  x_axis->Update();  // in the scene: it asks the scene about tiling
  y_axis->Update();
  addOverlayItem(actor->GetScene(), std::move(data));
  addOverlayItem(actor->GetScene(), std::move(overlay));
  renderer->AddActor(actor);
  return {{left, viewport.height - bottom - height, width, height}, xr.first, xr.second, yr.first, yr.second};
}

}  // namespace lidarloc::viz
