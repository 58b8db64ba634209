#pragma once
// The 2D drawing of figures: text, lines, markers and rectangles at pixel positions,
// painted as a VTK context item over a renderer (titles, legends, tick labels, colour
// and scale bars), and the style every figure shares. Internal to viz/: the chart and
// scene builders and the figure layout draw with it.
#include <vtkSystemIncludes.h>

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "viz/figure.h"

class vtkContextScene;
class vtkRenderer;
class vtkTextProperty;

namespace lidarloc::viz {

inline constexpr Color kText{0.08f, 0.08f, 0.08f};
inline constexpr Color kAxis{0.25f, 0.25f, 0.25f};
inline constexpr Color kGrid{0.86f, 0.86f, 0.86f};
inline constexpr Color kBackground{1.f, 1.f, 1.f};

// Font sizes at 1600x1000 [px].
inline constexpr double kTitleFont = 30, kSubtitleFont = 19, kPanelTitleFont = 23, kAxisTitleFont = 21, kTickFont = 18,
                        kLegendFont = 20;
// About one tick label per this many pixels along an axis (at 1600x1000).
inline constexpr double kXTickSpacing = 120, kYTickSpacing = 70;

// A length of the 1600x1000 design in pixels of a figure drawn at style.
int px(double value, double style);

struct TextStyle {
  double size = kTickFont;
  Color color = kText;
  bool bold = false;
  int horizontal = VTK_TEXT_LEFT;  // VTK_TEXT_LEFT / CENTERED / RIGHT
  int vertical = VTK_TEXT_BOTTOM;  // VTK_TEXT_BOTTOM / CENTERED / TOP
  double angle = 0;                // degrees, counter-clockwise
};

// DejaVu Sans where installed (fonts-dejavu-core): VTK's embedded Arial draws square
// brackets, as in "[m]", like parentheses.
void setFontFace(vtkTextProperty* p, bool bold);
void applyTextStyle(vtkTextProperty* p, const TextStyle& s, double style);
// Width and height in pixels of a string as drawn in style.
std::pair<int, int> textExtent(const std::string& text, const TextStyle& s, double style);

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
    std::vector<float> xy;            // x0, y0, x1, y1, ...
    std::vector<unsigned char> rgba;  // a colour per point, or empty for `color`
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
  double style = 1;                        // font scale for texts
};

void addOverlayItem(vtkContextScene* scene, Overlay overlay);
void addOverlay(vtkRenderer* renderer, Overlay overlay);

// A "nice" tick step (1, 2 or 5 times a power of ten) for about `count` ticks.
double niceStep(double span, int count);
std::string formatTick(double value, double step);
// The lo and hi quantiles of values (a sample of them for large clouds).
std::pair<double, double> percentileRange(std::vector<float> values, double lo, double hi);

// A vertical colour bar with ticks in the rectangle x, y, width, height (pixels),
// its label written upwards to the right of the tick labels.
void addColorBar(Overlay& overlay, const ColorScale& scale, std::pair<double, double> range, float x, float y,
                 float width, float height, double style);
// A scale bar in the lower left of a bird's-eye view: a round length of about a
// sixth of the width.
void addScaleBar(Overlay& overlay, double metres_per_pixel, ImageSize viewport, double style);

}  // namespace lidarloc::viz
