#pragma once
// Figures as plain data: what to draw, not how. plots/ fills these from results;
// viz/scenes.h turns them into VTK renderers, which the headless backend
// (viz/offscreen.h) renders to PNG and the interactive viewer shows in its window.
// Free of VTK headers on purpose: plots/ and the app include this widely.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace lidarloc::viz {

struct Color {
  float r = 0, g = 0, b = 0;  // each in [0, 1]
};

struct ImageSize {
  int width = 1600;
  int height = 1000;
};

enum class LineStyle { Solid, Dashed, Dotted, None };
enum class MarkerStyle { None, Circle, Square, Diamond, Cross, Plus };
enum class ColorMap { Viridis, Plasma, Turbo };

// A colour scale for values, drawn as a colour bar beside the panel.
struct ColorScale {
  std::string label;  // with units, e.g. "translation error [m]"
  // Unset: charts use the values' full range, scenes the 2nd..98th percentile.
  std::optional<std::pair<double, double>> range;
  ColorMap map = ColorMap::Viridis;
};

// One entry of a figure's legend: a line and/or marker swatch and its text.
struct LegendEntry {
  std::string label;
  Color color;
  LineStyle line = LineStyle::Solid;
  MarkerStyle marker = MarkerStyle::None;
};

// ---- 2D charts -----------------------------------------------------------------

// Points, a line through them, or bars at x (one per value).
struct Series {
  enum class Kind { Line, Bars };
  Kind kind = Kind::Line;
  std::vector<double> x, y;
  Color color;
  float width = 2.5f;  // line width in pixels at 1600x1000; for bars, their width in x units
  LineStyle line = LineStyle::Solid;
  MarkerStyle marker = MarkerStyle::None;
  float marker_size = 7.f;
  // When set, each point is coloured by its value on the panel's colour scale (a
  // path coloured by its error); values has one entry per point.
  std::vector<double> values;
};

struct Axis {
  std::string label;                               // with units, e.g. "x [m]"
  std::optional<std::pair<double, double>> range;  // else fitted to the data
  // Custom ticks (categories of a bar chart): position and text.
  std::vector<std::pair<double, std::string>> ticks;
};

struct ChartPanel {
  std::string title;
  Axis x_axis, y_axis;
  std::vector<Series> series;
  bool equal_aspect = false;              // a metre is as long on both axes (paths in a plane)
  std::optional<ColorScale> color_scale;  // for series with values
  // Labels above the bars, e.g. their values: one per bar, the bar series in order.
  std::vector<std::string> bar_labels;
  // Lines of text in the plot's top left corner: what the axes leave out ("icp leaves
  // the plot (to 512 m)").
  std::vector<std::string> notes;
};

// ---- 3D scenes -----------------------------------------------------------------

enum class CloudColoring { Fixed, Height, Intensity, Values };

struct CloudLayer {
  std::vector<Eigen::Vector3f> points;  // world frame [m]
  std::vector<float> intensity;         // for Intensity colouring, one per point
  std::vector<float> values;            // for Values colouring, one per point
  CloudColoring coloring = CloudColoring::Height;
  Color color;             // for Fixed colouring; the others use the panel's colour scale
  float point_size = 2.f;  // pixels at 1600x1000
  float opacity = 1.f;
};

struct PolylineLayer {
  std::vector<Eigen::Vector3d> points;
  Color color;
  float width = 3.f;  // pixels at 1600x1000
};

struct MarkerLayer {
  std::vector<Eigen::Vector3d> positions;
  Color color;
  float size = 14.f;  // diameter in pixels at 1600x1000
};

// Triangles with a colour each (a town's ground, roads, buildings).
struct MeshLayer {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Color> triangle_colors;  // one per triangle
  float opacity = 1.f;
};

struct Camera {
  enum class Kind {
    BirdsEye,     // straight down, parallel projection, +x right and +y up, fitting the scene
    Perspective,  // perspective from azimuth/elevation around the scene centre, fitting it
    Follow,       // behind and above the vehicle pose, looking along its heading
  };
  Kind kind = Kind::Perspective;
  double azimuth_deg = -60;                                    // Perspective: around +z, 0 = looking along +x
  double elevation_deg = 35;                                   // Perspective: above the horizon
  Eigen::Vector3d vehicle_position = Eigen::Vector3d::Zero();  // Follow
  double vehicle_heading = 0;                                  // Follow: yaw [rad]
  double follow_distance = 25;                                 // Follow: metres behind
  double follow_height = 12;                                   // Follow: metres above
  // Overrides the fitted region (BirdsEye and Perspective): min and max corners.
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> bounds;
};

struct ScenePanel {
  std::string title;
  std::vector<MeshLayer> meshes;
  std::vector<CloudLayer> clouds;
  std::vector<PolylineLayer> polylines;
  std::vector<MarkerLayer> markers;
  Camera camera;
  // The scale of every cloud not coloured Fixed (one scale per panel, so that the
  // scans of a map agree), drawn as a colour bar. Unset: viridis, labelled by the
  // first such cloud's colouring.
  std::optional<ColorScale> color_scale;
  bool scale_bar = true;  // a metric scale bar (BirdsEye only)
};

// ---- Figures -------------------------------------------------------------------

using Panel = std::variant<ChartPanel, ScenePanel>;

// A title and legend strip over a grid of panels, filled row by row.
struct Figure {
  std::string title;
  std::string subtitle;  // e.g. the recording and alignment used
  std::vector<LegendEntry> legend;
  int columns = 1;
  std::vector<double> column_weights;  // relative widths; empty: equal
  std::vector<double> row_weights;     // relative heights; empty: equal
  std::vector<Panel> panels;
};

// ---- Where things landed ------------------------------------------------------------

// A rectangle in pixels of an image, y growing downwards from the top row.
struct PixelRect {
  double x = 0, y = 0, width = 0, height = 0;
};

// A region of data coordinates shown in a pixel rectangle: a chart's axes, or the
// ground region seen by a bird's-eye view (x right, y up).
struct PlotArea {
  PixelRect rect;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  // Pixel position (x right, y down) of a data point.
  Eigen::Vector2d toPixel(double x, double y) const {
    return {rect.x + (x - x_min) / (x_max - x_min) * rect.width, rect.y + (y_max - y) / (y_max - y_min) * rect.height};
  }
};

struct PanelLayout {
  PixelRect viewport;
  std::optional<PlotArea> plot;  // charts and bird's-eye scenes
};

// The panels of a rendered figure in order, for tests and for picking in the viewer.
struct FigureLayout {
  std::vector<PanelLayout> panels;
  FigureLayout scaled(double factor) const {
    FigureLayout out = *this;
    auto scale = [factor](PixelRect& r) { r.x *= factor, r.y *= factor, r.width *= factor, r.height *= factor; };
    for (PanelLayout& p : out.panels) {
      scale(p.viewport);
      if (p.plot) scale(p.plot->rect);
    }
    return out;
  }
};

}  // namespace lidarloc::viz
