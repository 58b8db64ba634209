#include "viz/overlay.h"

#include <vtkBrush.h>
#include <vtkContext2D.h>
#include <vtkContextActor.h>
#include <vtkContextDevice2D.h>
#include <vtkContextItem.h>
#include <vtkContextScene.h>
#include <vtkObjectFactory.h>
#include <vtkPen.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkStdString.h>
#include <vtkTextProperty.h>
#include <vtkTextRenderer.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "viz/palette.h"

namespace lidarloc::viz {
namespace {

int vtkLineType(LineStyle s) {
  switch (s) {
    case LineStyle::Solid:
      return vtkPen::SOLID_LINE;
    case LineStyle::Dashed:
      return vtkPen::DASH_LINE;
    case LineStyle::Dotted:
      return vtkPen::DOT_LINE;
    case LineStyle::None:
      return vtkPen::NO_PEN;
  }
  return vtkPen::SOLID_LINE;
}

int vtkMarker(MarkerStyle m) {
  switch (m) {
    case MarkerStyle::None:
      return VTK_MARKER_NONE;
    case MarkerStyle::Circle:
      return VTK_MARKER_CIRCLE;
    case MarkerStyle::Square:
      return VTK_MARKER_SQUARE;
    case MarkerStyle::Diamond:
      return VTK_MARKER_DIAMOND;
    case MarkerStyle::Cross:
      return VTK_MARKER_CROSS;
    case MarkerStyle::Plus:
      return VTK_MARKER_PLUS;
  }
  return VTK_MARKER_NONE;
}

class OverlayItem : public vtkContextItem {
 public:
  static OverlayItem* New();
  vtkTypeMacro(OverlayItem, vtkContextItem)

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
        // Markers coloured by value (a heat map's cells) take the points' colours too.
        if (p.rgba.size() == p.xy.size() * 2)
          painter->DrawMarkers(vtkMarker(p.marker), false, p.xy.data(), n, p.rgba.data(), 4);
        else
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

}  // namespace

int px(double value, double style) { return std::max(1, static_cast<int>(std::lround(value * style))); }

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

void addColorBar(Overlay& overlay, const ColorScale& scale, std::pair<double, double> range, float x, float y,
                 float width, float height, double style) {
  constexpr int kSteps = 128;
  for (int i = 0; i < kSteps; ++i)
    overlay.rects.push_back(
        {x, y + height * i / kSteps, width, height / kSteps + 1.f, mapColor(scale.map, (i + 0.5) / kSteps)});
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
  overlay.texts.push_back(
      {x + width + px(18, style) + widest + px(kAxisTitleFont + 6, style), y + height / 2, scale.label, label});
}

void addScaleBar(Overlay& overlay, double metres_per_pixel, ImageSize viewport, double style) {
  const double target = metres_per_pixel * viewport.width / 6;
  const double magnitude = std::pow(10.0, std::floor(std::log10(target)));
  const double f = target / magnitude;
  const double length = (f < 2 ? 1 : f < 5 ? 2 : 5) * magnitude;
  const float bar = static_cast<float>(length / metres_per_pixel);
  const float x = px(40, style), y = px(40, style), tick = px(8, style);
  const float w = static_cast<float>(3 * style);
  overlay.rects.push_back(
      {x - px(10, style), y - px(12, style), bar + px(20, style), float(px(52, style)), kBackground});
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

}  // namespace lidarloc::viz
