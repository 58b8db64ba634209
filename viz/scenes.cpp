#include "viz/scenes.h"

#include <vtkActor.h>
#include <vtkAxis.h>
#include <vtkBrush.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkContext2D.h>
#include <vtkContextActor.h>
#include <vtkContextDevice2D.h>
#include <vtkContextItem.h>
#include <vtkContextScene.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkIdTypeArray.h>
#include <vtkObjectFactory.h>
#include <vtkPen.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataNormals.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkStringArray.h>
#include <vtkTextProperty.h>
#include <vtkTextRenderer.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>

#include "pipeline/common/error.h"
#include "viz/palette.h"

namespace lidarloc::viz {
namespace {

constexpr Color kText{0.08f, 0.08f, 0.08f};
constexpr Color kAxis{0.25f, 0.25f, 0.25f};
constexpr Color kGrid{0.86f, 0.86f, 0.86f};
constexpr Color kBackground{1.f, 1.f, 1.f};

// Font sizes at 1600x1000 [px].
constexpr double kTitleFont = 30, kSubtitleFont = 19, kPanelTitleFont = 23, kAxisTitleFont = 21,
                 kTickFont = 18, kLegendFont = 20;
// About one tick label per this many pixels along an axis (at 1600x1000).
constexpr double kXTickSpacing = 120, kYTickSpacing = 70;

int px(double value, double style) { return std::max(1, static_cast<int>(std::lround(value * style))); }

// ---- Text and overlays ----------------------------------------------------------

struct TextStyle {
  double size = kTickFont;
  Color color = kText;
  bool bold = false;
  int horizontal = VTK_TEXT_LEFT;   // VTK_TEXT_LEFT / CENTERED / RIGHT
  int vertical = VTK_TEXT_BOTTOM;   // VTK_TEXT_BOTTOM / CENTERED / TOP
  double angle = 0;                 // degrees, counter-clockwise
};

// DejaVu Sans where installed (fonts-dejavu-core): VTK's embedded Arial draws square
// brackets, as in "[m]", like parentheses.
void setFontFace(vtkTextProperty* p, bool bold) {
  static const std::string regular = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  static const std::string heavy = "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf";
  static const bool have_dejavu = std::filesystem::exists(regular) && std::filesystem::exists(heavy);
  if (have_dejavu) {
    p->SetFontFamily(VTK_FONT_FILE);
    p->SetFontFile((bold ? heavy : regular).c_str());
    p->SetBold(false);
  } else {
    p->SetFontFamilyToArial();
    p->SetBold(bold);
  }
}

void applyTextStyle(vtkTextProperty* p, const TextStyle& s, double style) {
  setFontFace(p, s.bold);
  p->SetFontSize(px(s.size, style));
  p->SetColor(s.color.r, s.color.g, s.color.b);
  p->SetItalic(false);
  p->SetShadow(false);
  p->SetJustification(s.horizontal);
  p->SetVerticalJustification(s.vertical);
  p->SetOrientation(s.angle);
}

// Width and height in pixels of a string as drawn in style.
std::pair<int, int> textExtent(const std::string& text, const TextStyle& s, double style) {
  if (text.empty()) return {0, 0};
  auto p = vtkSmartPointer<vtkTextProperty>::New();
  applyTextStyle(p, s, style);
  p->SetOrientation(0);
  int bbox[4] = {0, 0, 0, 0};
  if (!vtkTextRenderer::GetInstance()->GetBoundingBox(p, text, bbox, 72))
    return {static_cast<int>(text.size() * s.size * style * 0.55), px(s.size, style)};
  return {bbox[1] - bbox[0], bbox[3] - bbox[2]};
}

int vtkLineType(LineStyle s) {
  switch (s) {
    case LineStyle::Solid: return vtkPen::SOLID_LINE;
    case LineStyle::Dashed: return vtkPen::DASH_LINE;
    case LineStyle::Dotted: return vtkPen::DOT_LINE;
    case LineStyle::None: return vtkPen::NO_PEN;
  }
  return vtkPen::SOLID_LINE;
}

int vtkMarker(MarkerStyle m) {
  switch (m) {
    case MarkerStyle::None: return VTK_MARKER_NONE;
    case MarkerStyle::Circle: return VTK_MARKER_CIRCLE;
    case MarkerStyle::Square: return VTK_MARKER_SQUARE;
    case MarkerStyle::Diamond: return VTK_MARKER_DIAMOND;
    case MarkerStyle::Cross: return VTK_MARKER_CROSS;
    case MarkerStyle::Plus: return VTK_MARKER_PLUS;
  }
  return VTK_MARKER_NONE;
}

// Text, lines, markers and filled rectangles at pixel positions of the renderer they
// are drawn in: figure titles, legends, colour bars, scale bars, value labels.
struct Overlay {
  struct Text {
    float x, y;
    std::string text;
    TextStyle style;
  };
  struct Line {
    float x1, y1, x2, y2;
    Color color;
    float width;
    LineStyle style = LineStyle::Solid;
  };
  struct Marker {
    float x, y;
    MarkerStyle shape;
    Color color;
    float size;
  };
  struct Rect {
    float x, y, w, h;
    Color fill;
  };
  // A data series: a line through the points, and/or a marker at each.
  struct Polyline {
    std::vector<float> xy;             // x0, y0, x1, y1, ...
    std::vector<unsigned char> rgba;   // a colour per point, or empty for `color`
    Color color;
    float width = 1;
    LineStyle style = LineStyle::Solid;
    MarkerStyle marker = MarkerStyle::None;
    float marker_size = 0;
  };
  std::vector<Rect> rects;
  std::vector<Polyline> polylines;  // drawn in order, clipped to `clip` when set
  std::vector<Line> lines;
  std::vector<Marker> markers;
  std::vector<Text> texts;
  std::optional<std::array<int, 4>> clip;  // x, y, width, height
  double style = 1;  // font scale for texts
};

class OverlayItem : public vtkContextItem {
 public:
  static OverlayItem* New();
  vtkTypeMacro(OverlayItem, vtkContextItem);

  Overlay overlay;

  bool Paint(vtkContext2D* painter) override {
    painter->GetPen()->SetLineType(vtkPen::NO_PEN);
    for (const auto& r : overlay.rects) {
      painter->GetBrush()->SetColorF(r.fill.r, r.fill.g, r.fill.b);
      painter->GetBrush()->SetOpacity(255);
      painter->DrawRect(r.x, r.y, r.w, r.h);
    }
    if (overlay.clip) {
      int clip[4] = {(*overlay.clip)[0], (*overlay.clip)[1], (*overlay.clip)[2], (*overlay.clip)[3]};
      painter->GetDevice()->SetClipping(clip);
      painter->GetDevice()->EnableClipping(true);
    }
    for (auto& p : overlay.polylines) {
      const int n = static_cast<int>(p.xy.size() / 2);
      if (p.style != LineStyle::None && n >= 2) {
        painter->GetPen()->SetColorF(p.color.r, p.color.g, p.color.b);
        painter->GetPen()->SetOpacity(255);
        painter->GetPen()->SetWidth(p.width);
        painter->GetPen()->SetLineType(vtkLineType(p.style));
        if (p.rgba.size() == p.xy.size() * 2)
          painter->DrawPoly(p.xy.data(), n, p.rgba.data(), 4);
        else
          painter->DrawPoly(p.xy.data(), n);
      }
      if (p.marker != MarkerStyle::None && n >= 1) {
        painter->GetPen()->SetLineType(vtkPen::SOLID_LINE);
        painter->GetPen()->SetColorF(p.color.r, p.color.g, p.color.b);
        painter->GetPen()->SetOpacity(255);
        painter->GetPen()->SetWidth(p.marker_size);
        painter->DrawMarkers(vtkMarker(p.marker), false, p.xy.data(), n);
      }
    }
    if (overlay.clip) painter->GetDevice()->EnableClipping(false);
    for (const auto& l : overlay.lines) {
      painter->GetPen()->SetColorF(l.color.r, l.color.g, l.color.b);
      painter->GetPen()->SetOpacity(255);
      painter->GetPen()->SetWidth(l.width);
      painter->GetPen()->SetLineType(vtkLineType(l.style));
      painter->DrawLine(l.x1, l.y1, l.x2, l.y2);
    }
    for (const auto& m : overlay.markers) {
      painter->GetPen()->SetLineType(vtkPen::SOLID_LINE);
      painter->GetPen()->SetColorF(m.color.r, m.color.g, m.color.b);
      painter->GetPen()->SetOpacity(255);
      painter->GetPen()->SetWidth(m.size);
      float point[2] = {m.x, m.y};
      painter->DrawMarkers(vtkMarker(m.shape), false, point, 1);
    }
    for (const auto& t : overlay.texts) {
      if (t.text.empty()) continue;
      applyTextStyle(painter->GetTextProp(), t.style, overlay.style);
      painter->DrawString(t.x, t.y, t.text);
    }
    return true;
  }
};
vtkStandardNewMacro(OverlayItem);

void addOverlayItem(vtkContextScene* scene, Overlay overlay) {
  auto item = vtkSmartPointer<OverlayItem>::New();
  item->overlay = std::move(overlay);
  scene->AddItem(item);
}

void addOverlay(vtkRenderer* renderer, Overlay overlay) {
  auto actor = vtkSmartPointer<vtkContextActor>::New();
  addOverlayItem(actor->GetScene(), std::move(overlay));
  renderer->AddActor(actor);
}

// ---- Numbers --------------------------------------------------------------------

// A "nice" tick step (1, 2 or 5 times a power of ten) for about `count` ticks.
double niceStep(double span, int count) {
  if (!(span > 0)) return 1;
  const double raw = span / count;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * magnitude;
}

std::string formatTick(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(value) < step * 1e-6 ? 0.0 : value);
  return buf;
}

std::pair<double, double> percentileRange(std::vector<float> values, double lo, double hi) {
  if (values.empty()) return {0, 1};
  // A sample is enough for a colour range and keeps million-point clouds fast.
  const std::size_t stride = std::max<std::size_t>(1, values.size() / 200000);
  if (stride > 1) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < values.size(); i += stride) values[n++] = values[i];
    values.resize(n);
  }
  auto at = [&](double q) {
    const std::size_t k = static_cast<std::size_t>(q * (values.size() - 1));
    std::nth_element(values.begin(), values.begin() + k, values.end());
    return static_cast<double>(values[k]);
  };
  double a = at(lo), b = at(hi);
  if (!(b > a)) b = a + 1;
  return {a, b};
}

void setColor(vtkProperty* p, const Color& c) { p->SetColor(c.r, c.g, c.b); }

// ---- Colour bar -----------------------------------------------------------------

// A vertical colour bar with ticks in the rectangle x, y, width, height (pixels),
// its label written upwards to the right of the tick labels.
void addColorBar(Overlay& overlay, const ColorScale& scale, std::pair<double, double> range, float x, float y,
                 float width, float height, double style) {
  constexpr int kSteps = 128;
  for (int i = 0; i < kSteps; ++i)
    overlay.rects.push_back({x, y + height * i / kSteps, width, height / kSteps + 1.f,
                             mapColor(scale.map, (i + 0.5) / kSteps)});
  const float frame = static_cast<float>(style);
  overlay.lines.push_back({x, y, x + width, y, kAxis, frame});
  overlay.lines.push_back({x, y + height, x + width, y + height, kAxis, frame});
  overlay.lines.push_back({x, y, x, y + height, kAxis, frame});
  overlay.lines.push_back({x + width, y, x + width, y + height, kAxis, frame});
  const double span = range.second - range.first;
  const double step = niceStep(span, 5);
  TextStyle tick;
  tick.vertical = VTK_TEXT_CENTERED;
  int widest = 0;
  for (double v = std::ceil(range.first / step - 1e-9) * step; v <= range.second + step * 1e-9; v += step) {
    const float ty = y + static_cast<float>((v - range.first) / span) * height;
    overlay.lines.push_back({x + width, ty, x + width + px(6, style), ty, kAxis, frame});
    const std::string text = formatTick(v, step);
    overlay.texts.push_back({x + width + px(10, style), ty, text, tick});
    widest = std::max(widest, textExtent(text, tick, style).first);
  }
  TextStyle label;
  label.size = kAxisTitleFont;
  label.horizontal = VTK_TEXT_CENTERED;
  label.vertical = VTK_TEXT_TOP;
  label.angle = 90;
  overlay.texts.push_back({x + width + px(18, style) + widest + px(kAxisTitleFont + 6, style), y + height / 2,
                           scale.label, label});
}

// ---- Charts ---------------------------------------------------------------------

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

// Where a chart's axes go in its viewport, and the ranges they show.
struct ChartGeometry {
  bool has_values = false, has_bar = false;
  std::pair<double, double> xr, yr;
  float left = 0, bottom = 0, width = 0, height = 0;
};

// min_left: a left margin to keep at least (so that stacked charts line up).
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

PlotArea buildChart(vtkRenderer* renderer, const ChartPanel& panel, ImageSize viewport, double style,
                    float min_left) {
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
    overlay.texts.push_back({left + width / 2, viewport.height - static_cast<float>(px(12, style)), panel.title,
                             {kPanelTitleFont, kText, true, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0}});
  overlay.texts.push_back({left + width / 2, bottom - px(16, style) - tick_height, panel.x_axis.label,
                           {kAxisTitleFont, kText, false, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0}});
  overlay.texts.push_back({left - px(16, style) - widest_y_tick, bottom + height / 2, panel.y_axis.label,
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
        const Color c = mapColor(map, ((i < s.values.size() ? s.values[i] : vr.first) - vr.first) / (vr.second - vr.first));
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
      overlay.texts.push_back({top_centre.x(), top_centre.y() + px(6, style), panel.bar_labels[next_label++], bar_label});
    }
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

// ---- 3D scenes ------------------------------------------------------------------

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
    scale.label = first->coloring == CloudColoring::Height ? "height [m]"
                  : first->coloring == CloudColoring::Intensity ? "intensity" : "value";
  }
  const auto range = scale.range ? *scale.range : percentileRange(std::move(all), 0.02, 0.98);
  return std::make_pair(scale, range);
}

void addCloud(vtkRenderer* renderer, const CloudLayer& cloud, const std::optional<std::pair<ColorScale, std::pair<double, double>>>& scale,
              double style) {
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

// A scale bar in the lower left of a bird's-eye view: a round length of about a
// sixth of the width.
void addScaleBar(Overlay& overlay, double metres_per_pixel, ImageSize viewport, double style) {
  const double target = metres_per_pixel * viewport.width / 6;
  const double magnitude = std::pow(10.0, std::floor(std::log10(target)));
  const double f = target / magnitude;
  const double length = (f < 2 ? 1 : f < 5 ? 2 : 5) * magnitude;
  const float bar = static_cast<float>(length / metres_per_pixel);
  const float x = px(40, style), y = px(40, style), tick = px(8, style);
  const float w = static_cast<float>(3 * style);
  overlay.rects.push_back({x - px(10, style), y - px(12, style), bar + px(20, style), float(px(52, style)), kBackground});
  overlay.lines.push_back({x, y, x + bar, y, kText, w});
  overlay.lines.push_back({x, y - tick / 2, x, y + tick, kText, w});
  overlay.lines.push_back({x + bar, y - tick / 2, x + bar, y + tick, kText, w});
  char text[32];
  std::snprintf(text, sizeof text, length >= 1 ? "%.0f m" : "%.1f m", length);
  TextStyle label;
  label.size = kTickFont;
  label.horizontal = VTK_TEXT_CENTERED;
  overlay.texts.push_back({x + bar / 2, y + tick + px(4, style), text, label});
}

// Room a scene panel keeps around its 3D view for the title (top) and colour bar
// (right), in pixels.
struct SceneInsets {
  int top = 0, right = 0;
};
SceneInsets sceneInsets(const ScenePanel& panel, double style) {
  SceneInsets insets;
  if (!panel.title.empty()) insets.top = px(kPanelTitleFont + 26, style);
  if (sceneColorScale(panel)) insets.right = px(150, style);
  return insets;
}

// The title over a scene panel and its colour bar at the right, in a frame of
// frame pixels around a 3D view of content_height pixels below the title.
void addSceneDecorations(Overlay& overlay, const ScenePanel& panel, ImageSize frame, const SceneInsets& insets,
                         double style) {
  const int content_width = frame.width - insets.right, content_height = frame.height - insets.top;
  if (!panel.title.empty())
    overlay.texts.push_back({content_width / 2.f, float(frame.height - px(12, style)), panel.title,
                             {kPanelTitleFont, kText, true, VTK_TEXT_CENTERED, VTK_TEXT_TOP, 0}});
  if (const auto scale = sceneColorScale(panel)) {
    const float height = content_height * 0.7f;
    addColorBar(overlay, scale->first, scale->second, content_width + px(14, style), (content_height - height) / 2,
                px(22, style), height, style);
  }
}

// The 3D content of a scene panel in a renderer of viewport pixels, its camera set, a
// scale bar in bird's-eye views; plot receives the bird's-eye region.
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
                       focus[0] - half_w, focus[0] + half_w, focus[1] - half_h, focus[1] + half_h};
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

// ---- Figure layout --------------------------------------------------------------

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
      const Eigen::Vector3d eye = spec.vehicle_position - forward * spec.follow_distance +
                                  Eigen::Vector3d::UnitZ() * spec.follow_height;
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
      const ImageSize content{std::max(1, c.viewport.width - insets.right), std::max(1, c.viewport.height - insets.top)};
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
