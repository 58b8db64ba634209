#include "plots/figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <unordered_set>

#include "pipeline/common/error.h"
#include "pipeline/geometry/voxel_key.h"
#include "plots/value_axis.h"
#include "viz/palette.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::plots {
namespace {

using viz::Color;
using viz::Series;

constexpr float kReferenceWidth = 4.f;  // drawn under the estimates, so it shows as an outline
constexpr float kEstimateWidth = 2.2f;
constexpr float kLoopWidth = 2.f, kLoopMarkerSize = 9.f;
const Color kReferenceOnMap{0.f, 0.f, 0.f};

Series line(std::vector<double> x, std::vector<double> y, Color color, float width) {
  Series s;
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = color;
  s.width = width;
  return s;
}

Series marker(double x, double y, Color color, viz::MarkerStyle shape, float size = 13.f) {
  Series s;
  s.x = {x};
  s.y = {y};
  s.color = color;
  s.line = viz::LineStyle::None;
  s.marker = shape;
  s.marker_size = size;
  return s;
}

viz::LegendEntry legendLine(const std::string& label, Color color) { return {label, color}; }

std::vector<viz::LegendEntry> trajectoryLegend(const PoseSeries* reference, const std::vector<PoseSeries>& estimates,
                                               const MethodColors& colors) {
  std::vector<viz::LegendEntry> legend;
  if (reference) legend.push_back(legendLine(reference->name, viz::referenceColor()));
  for (const PoseSeries& e : estimates) legend.push_back(legendLine(e.name, colors.color(e.name)));
  return legend;
}

double timeOrigin(const PoseSeries& reference) {
  if (reference.times.empty() || reference.poses.empty())
    throw Error("the reference trajectory \"" + reference.name + "\" has no poses to plot");
  return reference.times.front();
}

void checkTrajectory(const PoseSeries& t) {
  if (t.times.size() != t.poses.size())
    throw Error("trajectory \"" + t.name + "\" has " + std::to_string(t.poses.size()) + " poses but " +
                std::to_string(t.times.size()) + " times");
}

std::vector<double> relativeTimes(const PoseSeries& t, double t0) {
  std::vector<double> out;
  out.reserve(t.times.size());
  for (double time : t.times) out.push_back(time - t0);
  return out;
}

// Angles unwrapped along the sequence so that the curve is continuous.
std::vector<double> unwrapped(std::vector<double> angles) {
  for (std::size_t i = 1; i < angles.size(); ++i) angles[i] = angles[i - 1] + wrapAngle(angles[i] - angles[i - 1]);
  return angles;
}

// Quaternions (w, x, y, z) with w >= 0 at the start and no sign flips afterwards.
std::vector<Eigen::Vector4d> continuousQuaternions(const std::vector<Pose>& poses) {
  std::vector<Eigen::Vector4d> out;
  for (const Pose& p : poses) {
    const Eigen::Quaterniond q = quaternionOf(p);
    Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
    if (!out.empty() && v.dot(out.back()) < 0) v = -v;
    out.push_back(v);
  }
  return out;
}

using Component = std::function<std::vector<double>(const PoseSeries&)>;

struct TimePanel {
  std::string title;
  std::string y_label;
  Component component;
  std::string unit;   // for the note on a series that leaves the plot
  double resolution;  // strays below this are not divergence
};

viz::Figure timeFigure(const std::string& title, const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                       const MethodColors& colors, const std::string& subtitle, const std::vector<TimePanel>& panels,
                       int columns) {
  checkTrajectory(reference);
  for (const PoseSeries& e : estimates) checkTrajectory(e);
  const double t0 = timeOrigin(reference);
  viz::Figure figure;
  figure.title = title;
  figure.subtitle = subtitle;
  figure.legend = trajectoryLegend(&reference, estimates, colors);
  figure.columns = columns;
  for (const TimePanel& p : panels) {
    viz::ChartPanel chart;
    chart.title = p.title;
    chart.x_axis.label = reference.time_label;
    chart.y_axis.label = p.y_label;
    chart.series.push_back(
        line(relativeTimes(reference, t0), p.component(reference), viz::referenceColor(), kReferenceWidth));
    std::vector<std::string> names;
    for (const PoseSeries& e : estimates) {
      chart.series.push_back(line(relativeTimes(e, t0), p.component(e), colors.color(e.name), kEstimateWidth));
      names.push_back(e.name);
    }
    clipDivergedSeries(chart, 1, names, p.resolution, p.unit);
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

Component positionComponent(int axis) {
  return [axis](const PoseSeries& t) {
    std::vector<double> v;
    for (const Pose& p : t.poses) v.push_back(p.translation()[axis]);
    return v;
  };
}

Component angleComponent(int which) {
  return [which](const PoseSeries& t) {
    std::vector<double> v;
    for (const Pose& p : t.poses) {
      const RollPitchYaw rpy = rpyFromRotation(p.linear());
      v.push_back(which == 0 ? rpy.roll : which == 1 ? rpy.pitch : rpy.yaw);
    }
    v = unwrapped(std::move(v));
    for (double& a : v) a *= kDegreesPerRadian;
    return v;
  };
}

Component quaternionComponent(int which) {
  return [which](const PoseSeries& t) {
    std::vector<double> v;
    for (const Eigen::Vector4d& q : continuousQuaternions(t.poses)) v.push_back(q[which]);
    return v;
  };
}

std::vector<double> coordinate(const std::vector<Pose>& poses, int axis) {
  std::vector<double> v;
  for (const Pose& p : poses) v.push_back(p.translation()[axis]);
  return v;
}

// Bounds of points with a margin, for cameras.
std::pair<Eigen::Vector3d, Eigen::Vector3d> boundsOf(const std::vector<Eigen::Vector3d>& points, double margin) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  if (points.empty()) lo.setZero(), hi.setZero();
  return {lo - Eigen::Vector3d::Constant(margin), hi + Eigen::Vector3d::Constant(margin)};
}

std::vector<Eigen::Vector3d> positionsOf(const PoseSeries& t) {
  std::vector<Eigen::Vector3d> out;
  for (const Pose& p : t.poses) out.push_back(p.translation());
  return out;
}

// Bounds of both paths' positions with a margin, for bird's-eye cameras.
std::pair<Eigen::Vector3d, Eigen::Vector3d> boundsOfPaths(const PoseSeries& a, const PoseSeries& b, double margin) {
  std::vector<Eigen::Vector3d> extent = positionsOf(a);
  for (const auto& p : positionsOf(b)) extent.push_back(p);
  return boundsOf(extent, margin);
}

// Positions moved to height z: drawn above everything in a view from straight above.
std::vector<Eigen::Vector3d> atHeight(std::vector<Eigen::Vector3d> points, double z) {
  for (auto& p : points) p.z() = z;
  return points;
}

float maxZ(const std::vector<Eigen::Vector3f>& points) {
  float z = -std::numeric_limits<float>::infinity();
  for (const auto& p : points) z = std::max(z, p.z());
  return std::isfinite(z) ? z : 0.f;
}

// The 2nd..98th percentile of the points' heights: a colour scale that a few points on
// roofs or below the ground do not stretch.
std::pair<double, double> heightRange(const std::vector<Eigen::Vector3f>& points) {
  std::vector<float> heights;
  for (const auto& p : points) heights.push_back(p.z());
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 50, heights.end());
  const double lo = heights[heights.size() / 50];
  std::nth_element(heights.begin(), heights.begin() + heights.size() * 49 / 50, heights.end());
  return {lo, std::max(lo + 0.5, static_cast<double>(heights[heights.size() * 49 / 50]))};
}

// The x-y box of a path: its lowest and highest x and y.
struct PlaneBox {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  void add(const Eigen::Vector2d& p) { lo = lo.cwiseMin(p), hi = hi.cwiseMax(p); }
  bool empty() const { return !(lo.x() <= hi.x()); }
  // How far p lies outside the box (0 inside).
  double outside(const Eigen::Vector2d& p) const { return (p - p.cwiseMax(lo).cwiseMin(hi)).norm(); }
};

// Whether a path that strays this far beyond the reference's box leaves the plot: more
// than kLogSpan times a few metres of slack, or half the drive's own size.
bool leavesThePlot(double stray, const PlaneBox& reference) {
  const double size = reference.empty() ? 0.0 : (reference.hi - reference.lo).maxCoeff();
  return stray > std::max(0.5 * size, kLogSpan * 1.0);
}

// "hardly moves (0.5 m across)" for a path whose extent is under 1/kLogSpan of the
// reference's: an estimate that stopped at its start.
std::optional<std::string> hardlyMoves(const PlaneBox& estimate, const PlaneBox& reference) {
  if (estimate.empty() || reference.empty()) return std::nullopt;
  const double size = (estimate.hi - estimate.lo).maxCoeff(), reference_size = (reference.hi - reference.lo).maxCoeff();
  if (size * kLogSpan >= reference_size) return std::nullopt;
  return "hardly moves (" + formatValue("%.2g", size) + " m across)";
}

// Shows only the box (with a margin) on both axes of a chart in the x-y plane.
void showOnly(viz::ChartPanel& chart, const PlaneBox& box) {
  const double margin = std::max(5.0, 0.06 * (box.hi - box.lo).maxCoeff());
  chart.x_axis.range = std::make_pair(box.lo.x() - margin, box.hi.x() + margin);
  chart.y_axis.range = std::make_pair(box.lo.y() - margin, box.hi.y() + margin);
}

}  // namespace

viz::Color MethodColors::color(const std::string& method) const {
  const auto it = std::find(methods_.begin(), methods_.end(), method);
  // A method missing from the list still gets a colour, after the listed ones.
  return viz::methodColor(static_cast<std::size_t>(it - methods_.begin()));
}

namespace {

// From above: each loop closure of an estimate joins the two poses it constrains (a
// line as long as the estimate keeps them apart), marked where the revisit was found.
void addLoopClosures(viz::ChartPanel& chart, const PoseSeries& estimate, Color color) {
  if (estimate.loops.empty()) return;
  Series found;
  found.color = color;
  found.line = viz::LineStyle::None;
  found.marker = viz::MarkerStyle::Cross;
  found.marker_size = kLoopMarkerSize;
  for (const auto& [query, match] : estimate.loops) {
    if (query >= estimate.poses.size() || match >= estimate.poses.size())
      throw Error("a loop closure of \"" + estimate.name + "\" names a pose it does not have");
    const Eigen::Vector3d a = estimate.poses[query].translation(), b = estimate.poses[match].translation();
    Series edge = line({a.x(), b.x()}, {a.y(), b.y()}, color, kLoopWidth);
    edge.line = viz::LineStyle::Dashed;
    chart.series.push_back(std::move(edge));
    found.x.push_back(a.x());
    found.y.push_back(a.y());
  }
  chart.series.push_back(std::move(found));
}

}  // namespace

viz::Figure pathFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                       const MethodColors& colors, const std::string& subtitle) {
  checkTrajectory(reference);
  timeOrigin(reference);
  viz::Figure figure;
  figure.title = "Path";
  figure.subtitle = subtitle;
  figure.legend = trajectoryLegend(&reference, estimates, colors);
  for (const PoseSeries& e : estimates)
    if (!e.loops.empty())
      figure.legend.push_back(
          {e.name + ": " + std::to_string(e.loops.size()) + (e.loops.size() == 1 ? " loop closure" : " loop closures"),
           colors.color(e.name), viz::LineStyle::Dashed, viz::MarkerStyle::Cross});
  figure.legend.push_back({"start", viz::referenceColor(), viz::LineStyle::None, viz::MarkerStyle::Circle});
  figure.columns = 2;
  figure.column_weights = {0.58, 0.42};
  const Eigen::Vector3d start = reference.poses.front().translation();
  for (int vertical : {1, 2}) {
    viz::ChartPanel chart;
    chart.title = vertical == 1 ? "x-y plane (top view)" : "x-z plane (side view)";
    chart.x_axis.label = "x [m]";
    chart.y_axis.label = vertical == 1 ? "y [m]" : "z [m]";
    chart.equal_aspect = vertical == 1;
    chart.series.push_back(line(coordinate(reference.poses, 0), coordinate(reference.poses, vertical),
                                viz::referenceColor(), kReferenceWidth));
    // Fitted to the reference and the estimates that stay near it; one that diverged is
    // drawn clipped, with a note.
    PlaneBox reference_box, shown;
    for (const Pose& p : reference.poses) reference_box.add({p.translation().x(), p.translation()[vertical]});
    shown = reference_box;
    for (const PoseSeries& e : estimates) {
      chart.series.push_back(
          line(coordinate(e.poses, 0), coordinate(e.poses, vertical), colors.color(e.name), kEstimateWidth));
      if (vertical == 1) addLoopClosures(chart, e, colors.color(e.name));
      double stray = 0;
      for (const Pose& p : e.poses)
        stray = std::max(stray, reference_box.outside({p.translation().x(), p.translation()[vertical]}));
      PlaneBox estimate_box;
      for (const Pose& p : e.poses) estimate_box.add({p.translation().x(), p.translation()[vertical]});
      if (leavesThePlot(stray, reference_box)) {
        chart.notes.push_back(e.name + " leaves the plot (up to " + formatValue("%.0f", stray) + " m off)");
      } else {
        shown.add(estimate_box.lo);
        shown.add(estimate_box.hi);
        if (const auto stuck = hardlyMoves(estimate_box, reference_box); stuck && vertical == 1)
          chart.notes.push_back(e.name + " " + *stuck);
      }
    }
    if (!chart.notes.empty()) showOnly(chart, shown);
    chart.series.push_back(marker(start.x(), start[vertical], viz::referenceColor(), viz::MarkerStyle::Circle));
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

viz::Figure positionFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                           const MethodColors& colors, const std::string& subtitle) {
  return timeFigure("Position over time", reference, estimates, colors, subtitle,
                    {{"x", "x [m]", positionComponent(0), "m", 1.0},
                     {"y", "y [m]", positionComponent(1), "m", 1.0},
                     {"z", "z [m]", positionComponent(2), "m", 1.0}},
                    1);
}

viz::Figure orientationFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                              const MethodColors& colors, const std::string& subtitle) {
  return timeFigure("Orientation over time (roll, pitch, yaw)", reference, estimates, colors, subtitle,
                    {{"roll", "roll [deg]", angleComponent(0), "deg", 1.0},
                     {"pitch", "pitch [deg]", angleComponent(1), "deg", 1.0},
                     {"yaw (unwrapped)", "yaw [deg]", angleComponent(2), "deg", 1.0}},
                    1);
}

viz::Figure quaternionFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                             const MethodColors& colors, const std::string& subtitle) {
  return timeFigure("Orientation quaternion over time", reference, estimates, colors, subtitle,
                    {{"w", "w", quaternionComponent(0), "", 0.02},
                     {"x", "x", quaternionComponent(1), "", 0.02},
                     {"y", "y", quaternionComponent(2), "", 0.02},
                     {"z", "z", quaternionComponent(3), "", 0.02}},
                    2);
}

namespace {

// Per-frame error series, one line per method in each panel, over time from the
// earliest frame of any method. value(e, i) is panel's value at frame i of e, for the
// first frames(e) frames.
struct ErrorPanel {
  std::string title;
  std::string unit;
  std::function<double(const MethodErrors&, std::size_t)> value;
};

viz::Figure errorSeriesFigure(const std::vector<MethodErrors>& errors, const MethodColors& colors, std::string title,
                              const std::string& subtitle, const std::vector<ErrorPanel>& panels,
                              const std::function<std::size_t(const MethodErrors&)>& frames) {
  if (errors.empty()) throw Error("no method errors to plot");
  double t0 = std::numeric_limits<double>::infinity();
  for (const MethodErrors& e : errors)
    if (!e.times.empty()) t0 = std::min(t0, e.times.front());
  if (!std::isfinite(t0)) throw Error("the methods' error series are empty");
  viz::Figure figure;
  figure.title = std::move(title);
  figure.subtitle = subtitle;
  for (const MethodErrors& e : errors) figure.legend.push_back(legendLine(e.method, colors.color(e.method)));
  figure.columns = 2;
  for (const ErrorPanel& panel : panels) {
    viz::ChartPanel chart;
    chart.title = panel.title;
    chart.x_axis.label = errors.front().time_label;
    chart.y_axis.label = "error [" + panel.unit + "]";
    std::vector<std::string> names;
    for (const MethodErrors& e : errors) {
      names.push_back(e.method);
      std::vector<double> t, v;
      for (std::size_t i = 0; i < std::min(e.times.size(), frames(e)); ++i) {
        t.push_back(e.times[i] - t0);
        v.push_back(panel.value(e, i));
      }
      chart.series.push_back(line(std::move(t), std::move(v), colors.color(e.method), kEstimateWidth));
    }
    // Errors of a few centimetres or a tenth of a degree are not divergence.
    clipDivergedSeries(chart, 0, names, panel.unit == "m" ? 0.05 : 0.1, panel.unit);
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

}  // namespace

viz::Figure axisErrorFigure(const std::vector<MethodErrors>& errors, const MethodColors& colors,
                            const std::string& subtitle) {
  // Row by row: x | roll, y | pitch, z | yaw.
  const char* axes[3] = {"x", "y", "z"};
  const char* angles[3] = {"roll", "pitch", "yaw"};
  std::vector<ErrorPanel> panels;
  for (int row = 0; row < 3; ++row) {
    panels.push_back({std::string(axes[row]) + " error", "m",
                      [row](const MethodErrors& e, std::size_t i) { return e.translation[i][row]; }});
    panels.push_back({std::string(angles[row]) + " error", "deg",
                      [row](const MethodErrors& e, std::size_t i) { return e.rotation[i][row] * kDegreesPerRadian; }});
  }
  return errorSeriesFigure(errors, colors, "Per-axis error over time (estimate - reference)", subtitle, panels,
                           [](const MethodErrors& e) { return std::min(e.translation.size(), e.rotation.size()); });
}

viz::Figure vehicleErrorFigure(const std::vector<MethodErrors>& errors, const MethodColors& colors,
                               const std::string& subtitle) {
  const std::vector<ErrorPanel> panels = {
      {"translation error", "m", [](const MethodErrors& e, std::size_t i) { return e.vehicle_translation[i].norm(); }},
      {"yaw error", "deg", [](const MethodErrors& e, std::size_t i) { return e.rotation[i].z() * kDegreesPerRadian; }},
      {"longitudinal error (forward +)", "m",
       [](const MethodErrors& e, std::size_t i) { return e.vehicle_translation[i].x(); }},
      {"lateral error (left +)", "m",
       [](const MethodErrors& e, std::size_t i) { return e.vehicle_translation[i].y(); }}};
  return errorSeriesFigure(
      errors, colors, "Error in the vehicle frame over time", subtitle, panels,
      [](const MethodErrors& e) { return std::min(e.vehicle_translation.size(), e.rotation.size()); });
}

viz::Figure ateFigure(const PoseSeries& reference, const std::vector<MethodErrors>& errors, const MethodColors& colors,
                      const std::string& subtitle) {
  checkTrajectory(reference);
  if (errors.empty()) throw Error("no method errors to plot");
  viz::Figure figure;
  figure.title = "Path coloured by absolute trajectory error";
  figure.subtitle = subtitle;
  figure.legend.push_back(legendLine(reference.name, viz::referenceColor()));
  figure.columns = std::min<int>(3, static_cast<int>(errors.size()));
  for (const MethodErrors& e : errors) {
    viz::ChartPanel chart;
    chart.title = e.method;
    chart.x_axis.label = "x [m]";
    chart.y_axis.label = "y [m]";
    chart.equal_aspect = true;
    // Each method on its own scale: one that diverged would flatten the others' colours.
    double max_error = 0;
    for (double a : e.ate)
      if (std::isfinite(a)) max_error = std::max(max_error, a);
    chart.color_scale =
        viz::ColorScale{"translation error [m]", std::make_pair(0.0, std::max(max_error, 1e-3)), viz::ColorMap::Plasma};
    chart.series.push_back(
        line(coordinate(reference.poses, 0), coordinate(reference.poses, 1), viz::referenceColor(), 2.f));
    Series path;
    for (std::size_t i = 0; i < e.positions.size() && i < e.ate.size(); ++i) {
      path.x.push_back(e.positions[i].x());
      path.y.push_back(e.positions[i].y());
      path.values.push_back(e.ate[i]);
    }
    path.width = 5.f;
    path.color = colors.color(e.method);
    // An estimate that diverged would shrink the reference to a dot: the panel keeps the
    // reference's frame and says where the estimate went.
    PlaneBox box;
    for (const Pose& p : reference.poses) box.add(p.translation().head<2>());
    double stray = 0, squares = 0;
    for (std::size_t i = 0; i < path.x.size(); ++i) stray = std::max(stray, box.outside({path.x[i], path.y[i]}));
    for (double a : e.ate) squares += std::isfinite(a) ? a * a : 0.0;
    const std::string rmse = formatValue("%.3g", std::sqrt(squares / std::max<std::size_t>(1, e.ate.size())));
    PlaneBox estimate_box;
    for (std::size_t i = 0; i < path.x.size(); ++i) estimate_box.add({path.x[i], path.y[i]});
    const std::optional<std::string> stuck = hardlyMoves(estimate_box, box);
    // Two short lines: a panel of three in a row is narrow.
    if (leavesThePlot(stray, box)) {
      showOnly(chart, box);
      chart.notes = {"estimate leaves the plot",
                     "ATE RMSE " + rmse + " m, up to " + formatValue("%.0f", stray) + " m off"};
    } else if (stuck) {
      chart.notes = {"estimate " + *stuck, "ATE RMSE " + rmse + " m"};
    }
    const bool mark_end = stuck && !path.x.empty();
    const Eigen::Vector2d end = mark_end ? Eigen::Vector2d(path.x.back(), path.y.back()) : Eigen::Vector2d::Zero();
    chart.series.push_back(std::move(path));
    // A path that hardly moves is a dot the reference hides: a marker shows where it is.
    if (mark_end)
      chart.series.push_back(marker(end.x(), end.y(), colors.color(e.method), viz::MarkerStyle::Diamond, 18.f));
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

viz::Figure driftFigure(const std::vector<DriftCurve>& curves, const MethodColors& colors,
                        const std::string& subtitle) {
  if (curves.empty()) throw Error("no drift curves to plot");
  viz::Figure figure;
  figure.title = "Drift against segment length (KITTI odometry metric)";
  figure.subtitle = subtitle;
  for (const DriftCurve& c : curves)
    figure.legend.push_back({c.method, colors.color(c.method), viz::LineStyle::Solid, viz::MarkerStyle::Circle});
  figure.columns = 2;
  for (int rotation = 0; rotation < 2; ++rotation) {
    viz::ChartPanel chart;
    chart.title = rotation ? "rotation drift" : "translation drift";
    chart.x_axis.label = "segment length [m]";
    chart.y_axis.label = rotation ? "rotation error [deg/100 m]" : "translation error [%]";
    std::vector<double> all;
    for (const DriftCurve& c : curves)
      for (double v : rotation ? c.rotation_deg_per_100m : c.translation_percent) all.push_back(v);
    // A method that diverged drifts 100 % beside others' 0.1 %: a log axis then.
    const ValueAxis y(all, chart.y_axis.label);
    double top = 0;
    for (const DriftCurve& c : curves) {
      Series s = line(c.lengths, rotation ? c.rotation_deg_per_100m : c.translation_percent, colors.color(c.method),
                      kEstimateWidth);
      s.marker = viz::MarkerStyle::Circle;
      s.marker_size = 10.f;
      for (double& v : s.y)
        if (std::isfinite(v)) top = std::max(top, v), v = y(v);
      chart.series.push_back(std::move(s));
    }
    chart.y_axis = y.axis();
    // Drift is not negative: a linear axis starts at zero.
    if (!y.logarithmic()) chart.y_axis.range = std::make_pair(0.0, top > 0 ? top * 1.12 : 1.0);
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

viz::Figure comparisonFigure(const std::vector<MethodSummary>& summaries, const MethodColors& colors,
                             const std::string& subtitle) {
  if (summaries.empty()) throw Error("no method summaries to compare");
  viz::Figure figure;
  figure.title = "Method comparison";
  figure.subtitle = subtitle;
  figure.columns = 2;
  for (int metric = 0; metric < 2; ++metric) {
    viz::ChartPanel chart;
    chart.title = metric == 0 ? "accuracy: ATE RMSE (lower is better)" : "speed: processing rate (higher is better)";
    std::vector<double> all;
    for (const MethodSummary& m : summaries) all.push_back(metric == 0 ? m.ate_rmse : m.hz.value_or(0.0));
    // One method at 80 m beside others' 0.1 m: bars on a log axis, rising from its foot.
    const ValueAxis y(all, metric == 0 ? "ATE RMSE [m]" : "rate [Hz]");
    chart.y_axis = y.axis();
    for (std::size_t i = 0; i < summaries.size(); ++i) {
      const MethodSummary& m = summaries[i];
      chart.x_axis.ticks.emplace_back(static_cast<double>(i), m.method);
      if (metric == 1 && !m.hz) {
        chart.bar_labels.push_back("n/a");  // a bar of height 0 carries the label
      } else {
        chart.bar_labels.push_back(metric == 0 ? formatValue("%.3f m", m.ate_rmse) : formatValue("%.1f Hz", *m.hz));
      }
      Series bar;
      bar.kind = Series::Kind::Bars;
      bar.x = {static_cast<double>(i)};
      bar.y = {y(metric == 0 ? m.ate_rmse : m.hz.value_or(0.0))};
      bar.color = colors.color(m.method);
      bar.width = 0.6f;
      chart.series.push_back(std::move(bar));
    }
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

viz::Figure alignmentFigure(const PointCloud& target, const PointCloud& source, const Pose& source_to_target,
                            const std::string& method, const std::string& subtitle, double crop_radius) {
  if (target.empty() || source.empty()) throw Error("alignment figure: a scan is empty");
  auto cropped = [&](const PointCloud& cloud, const Pose& transform) {
    viz::CloudLayer layer;
    const Eigen::Affine3f t = transform.cast<float>();
    for (const Eigen::Vector3f& p : cloud.points) {
      const Eigen::Vector3f q = t * p;
      if (q.head<2>().norm() <= crop_radius) layer.points.push_back(q);
    }
    layer.coloring = viz::CloudColoring::Fixed;
    layer.point_size = 2.f;
    return layer;
  };
  viz::Figure figure;
  figure.title = "Scan alignment: before and after registration";
  figure.subtitle = subtitle;
  figure.legend = {{"target scan (k+1)", viz::scanColor(0), viz::LineStyle::None, viz::MarkerStyle::Circle},
                   {"source scan (k)", viz::scanColor(1), viz::LineStyle::None, viz::MarkerStyle::Circle}};
  figure.columns = 2;
  for (int after = 0; after < 2; ++after) {
    viz::ScenePanel panel;
    panel.title = after ? "after: " + method + " estimate" : "before: identity";
    viz::CloudLayer t = cropped(target, Pose::Identity());
    t.color = viz::scanColor(0);
    viz::CloudLayer s = cropped(source, after ? source_to_target : Pose::Identity());
    s.color = viz::scanColor(1);
    panel.clouds = {std::move(t), std::move(s)};
    panel.camera.kind = viz::Camera::Kind::BirdsEye;
    panel.camera.bounds =
        std::make_pair(Eigen::Vector3d(-crop_radius, -crop_radius, -5), Eigen::Vector3d(crop_radius, crop_radius, 5));
    figure.panels.push_back(std::move(panel));
  }
  return figure;
}

std::vector<Eigen::Vector3f> accumulateMap(const std::vector<const PointCloud*>& scans, const std::vector<Pose>& poses,
                                           double voxel_size, double max_range) {
  if (scans.size() != poses.size())
    throw Error("map: " + std::to_string(scans.size()) + " scans but " + std::to_string(poses.size()) + " poses");
  if (!(voxel_size > 0)) throw Error("map: the voxel size must be positive");
  // One point per voxel (the first to land there): cheap, and keeps the map's detail
  // at the voxel size.
  std::unordered_set<VoxelKey> occupied;
  std::vector<Eigen::Vector3f> map;
  const auto inv = static_cast<float>(1.0 / voxel_size);
  const float range2 = static_cast<float>(max_range * max_range);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const Eigen::Affine3f pose = poses[i].cast<float>();
    for (const Eigen::Vector3f& p : scans[i]->points) {
      if (p.squaredNorm() > range2) continue;
      const Eigen::Vector3f q = pose * p;
      if (occupied.insert(keyOf(q, inv)).second) map.push_back(q);
    }
  }
  return map;
}

viz::Figure mapFigure(const std::vector<Eigen::Vector3f>& reference_map,
                      const std::vector<Eigen::Vector3f>& estimated_map, const PoseSeries& reference,
                      const PoseSeries& estimate, const MethodColors& colors, const std::string& subtitle) {
  if (reference_map.empty() || estimated_map.empty()) throw Error("map figure: a map is empty");
  // Both panels share the region and the height scale, so that they compare at a glance.
  const auto [lo, hi] = boundsOfPaths(reference, estimate, 25.0);
  const double top = std::max(maxZ(reference_map), maxZ(estimated_map)) + 1.0;
  const auto [z_lo, z_hi] = heightRange(reference_map);

  viz::Figure figure;
  figure.title = "Map accumulated from poses: reference vs " + estimate.name;
  figure.subtitle = subtitle;
  figure.legend = {legendLine(reference.name + " trajectory", kReferenceOnMap),
                   legendLine(estimate.name + " trajectory", colors.color(estimate.name))};
  figure.columns = 2;
  for (int estimated = 0; estimated < 2; ++estimated) {
    viz::ScenePanel panel;
    panel.title = estimated ? "map from " + estimate.name + " poses" : "map from " + reference.name + " poses";
    viz::CloudLayer cloud;
    cloud.points = estimated ? estimated_map : reference_map;
    cloud.coloring = viz::CloudColoring::Height;
    cloud.point_size = 1.6f;
    panel.clouds.push_back(std::move(cloud));
    panel.color_scale = viz::ColorScale{"height [m]", std::make_pair(z_lo, z_hi), viz::ColorMap::Viridis};
    panel.polylines.push_back({atHeight(positionsOf(reference), top), kReferenceOnMap, 3.5f});
    panel.polylines.push_back({atHeight(positionsOf(estimate), top + 0.1), colors.color(estimate.name), 3.f});
    panel.camera.kind = viz::Camera::Kind::BirdsEye;
    panel.camera.bounds = std::make_pair(Eigen::Vector3d(lo.x(), lo.y(), z_lo), Eigen::Vector3d(hi.x(), hi.y(), top));
    figure.panels.push_back(std::move(panel));
  }
  return figure;
}

viz::Figure townFigure(const ColoredMesh& town, const std::vector<Eigen::Vector3d>& route, const std::string& town_name,
                       const std::string& subtitle) {
  if (town.triangles.empty()) throw Error("town figure: the town mesh is empty");
  if (route.size() < 2) throw Error("town figure: the route has fewer than two points");
  const double top = maxZ(town.vertices) + 1.0;
  viz::Figure figure;
  figure.title = "Town " + town_name + " from above, with the route";
  figure.subtitle = subtitle;
  const Color route_color = viz::referenceColor();
  figure.legend = {legendLine("route", route_color),
                   {"start", viz::methodColor(2), viz::LineStyle::None, viz::MarkerStyle::Circle},
                   {"end", viz::methodColor(1), viz::LineStyle::None, viz::MarkerStyle::Circle}};
  viz::ScenePanel panel;
  panel.meshes.push_back({town.vertices, town.triangles, town.triangle_colors, 1.f});
  // A white casing under the black route keeps it visible on dark asphalt. Lines are
  // drawn as tubes whose depth bulges by their width, so the route sits well above.
  panel.polylines.push_back({atHeight(route, top), {1.f, 1.f, 1.f}, 9.f});
  panel.polylines.push_back({atHeight(route, top + 20), route_color, 4.f});
  panel.markers.push_back(
      {{Eigen::Vector3d(route.front().x(), route.front().y(), top + 40)}, viz::methodColor(2), 20.f});
  panel.markers.push_back({{Eigen::Vector3d(route.back().x(), route.back().y(), top + 40)}, viz::methodColor(1), 20.f});
  panel.camera.kind = viz::Camera::Kind::BirdsEye;
  figure.panels.push_back(std::move(panel));
  return figure;
}

}  // namespace lidarloc::plots

namespace lidarloc::plots {

std::vector<Eigen::Vector3f> topSurface(const PointCloud& map, double cell_size, const Eigen::Vector2d& lo,
                                        const Eigen::Vector2d& hi) {
  if (!(cell_size > 0)) throw Error("top surface: the cell size must be positive");
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(0.0);
  const auto columns = static_cast<std::size_t>(std::ceil(extent.x() / cell_size)) + 1;
  const auto rows = static_cast<std::size_t>(std::ceil(extent.y() / cell_size)) + 1;
  if (columns * rows > kTopSurfaceMaxCells) throw Error("top surface: the region is too large for its cell size");
  if (map.points.size() >= std::numeric_limits<std::uint32_t>::max()) throw Error("top surface: too many points");
  constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> highest(columns * rows, kEmpty);
  for (std::size_t i = 0; i < map.points.size(); ++i) {
    const Eigen::Vector3f& p = map.points[i];
    if (!(p.x() >= lo.x() && p.y() >= lo.y() && p.x() <= hi.x() && p.y() <= hi.y())) continue;
    const auto c = static_cast<std::size_t>((p.x() - lo.x()) / cell_size);
    const auto r = static_cast<std::size_t>((p.y() - lo.y()) / cell_size);
    std::uint32_t& h = highest[r * columns + c];
    if (h == kEmpty || map.points[h].z() < p.z()) h = static_cast<std::uint32_t>(i);
  }
  std::vector<Eigen::Vector3f> top;
  for (std::uint32_t h : highest)
    if (h != kEmpty) top.push_back(map.points[h]);
  return top;
}

viz::Figure priorMapFigure(const std::vector<Eigen::Vector3f>& map_points, double cell_size,
                           const PoseSeries& reference, const PoseSeries& estimate,
                           const std::vector<Eigen::Vector3d>& flagged, const MethodColors& colors,
                           const std::string& subtitle) {
  if (map_points.empty()) throw Error("prior map figure: no map points in the region of the path");
  checkTrajectory(estimate);
  const auto [lo, hi] = boundsOfPaths(reference, estimate, kPriorMapMargin);
  const double top = maxZ(map_points) + 1.0;
  const auto [z_lo, z_hi] = heightRange(map_points);

  viz::Figure figure;
  figure.title = "Localization in the prior map: " + estimate.name;
  figure.subtitle = subtitle;
  figure.legend = {legendLine(reference.name + " trajectory", kReferenceOnMap),
                   legendLine(estimate.name + " trajectory (map frame)", colors.color(estimate.name))};
  const Color flag_color{0.9f, 0.1f, 0.1f};
  if (!flagged.empty())
    figure.legend.push_back(
        {"flagged frames (bridged or lost)", flag_color, viz::LineStyle::None, viz::MarkerStyle::Circle});
  viz::ScenePanel panel;
  panel.title = "prior map from above (highest point per cell)";
  viz::CloudLayer cloud;
  cloud.points = map_points;
  cloud.coloring = viz::CloudColoring::Height;
  // Points about a cell wide, so that the ground reads as a surface: the panel spans
  // roughly 1500x850 of the 1600x1000 pixels that point sizes refer to.
  const double metres_per_pixel = std::max((hi.x() - lo.x()) / 1500, (hi.y() - lo.y()) / 850);
  cloud.point_size = static_cast<float>(std::clamp(1.2 * cell_size / metres_per_pixel, 1.5, 10.0));
  panel.clouds.push_back(std::move(cloud));
  panel.color_scale = viz::ColorScale{"height [m]", std::make_pair(z_lo, z_hi), viz::ColorMap::Viridis};
  // The estimate over a wider reference: where they part, the black shows.
  panel.polylines.push_back({atHeight(positionsOf(reference), top), {1.f, 1.f, 1.f}, 12.f});
  panel.polylines.push_back({atHeight(positionsOf(reference), top + 5), kReferenceOnMap, 8.f});
  panel.polylines.push_back({atHeight(positionsOf(estimate), top + 10), colors.color(estimate.name), 4.f});
  if (!flagged.empty()) panel.markers.push_back({atHeight(flagged, top + 15), flag_color, 9.f});
  panel.camera.kind = viz::Camera::Kind::BirdsEye;
  panel.camera.bounds = std::make_pair(Eigen::Vector3d(lo.x(), lo.y(), z_lo), Eigen::Vector3d(hi.x(), hi.y(), top));
  figure.panels.push_back(std::move(panel));
  return figure;
}

namespace {

const Color kMovingPoints{0.85f, 0.1f, 0.75f};
const Color kWorstArea{0.9f, 0.1f, 0.1f};

void checkMapErrors(const MapErrors& e) {
  if (e.points.empty() || e.distance.size() != e.points.size() || e.moving.size() != e.points.size())
    throw Error("map accuracy figure: no points, or not one distance and one moving flag per point");
  if (!(e.scale_max > 0)) throw Error("map accuracy figure: the colour scale's top must be positive");
}

viz::ColorScale distanceScale(const MapErrors& e) {
  return {"distance to the true surface [m]", std::make_pair(0.0, e.scale_max), viz::ColorMap::Turbo};
}

// A map's static and moving points as two cloud layers.
std::pair<viz::CloudLayer, viz::CloudLayer> errorLayers(const MapErrors& e, const std::vector<std::size_t>& shown,
                                                        float point_size) {
  viz::CloudLayer fixed, moved;
  fixed.coloring = viz::CloudColoring::Values;
  moved.coloring = viz::CloudColoring::Fixed;
  moved.color = kMovingPoints;
  fixed.point_size = moved.point_size = point_size;
  for (std::size_t i : shown) {
    if (e.moving[i]) {
      moved.points.push_back(e.points[i]);
    } else {
      fixed.points.push_back(e.points[i]);
      fixed.values.push_back(std::min(e.distance[i], static_cast<float>(e.scale_max)));
    }
  }
  return {std::move(fixed), std::move(moved)};
}

std::vector<Eigen::Vector3d> rectangle(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double z) {
  return {{lo.x(), lo.y(), z}, {hi.x(), lo.y(), z}, {hi.x(), hi.y(), z}, {lo.x(), hi.y(), z}, {lo.x(), lo.y(), z}};
}

}  // namespace

viz::Figure mapAccuracyFigure(const MapErrors& e, const std::string& subtitle) {
  checkMapErrors(e);
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& p : e.points) box.extend(p);
  const Eigen::Vector3f size = box.sizes();
  // One point per cell of about two pixels: the one with the largest distance, so that
  // errors show from above even under a roof or a crown.
  const double cell = std::max({static_cast<double>(size.x()) / 750, static_cast<double>(size.y()) / 425, 0.05});
  std::map<std::pair<long, long>, std::size_t> worst_in_cell;
  for (std::size_t i = 0; i < e.points.size(); ++i) {
    const std::pair<long, long> key{static_cast<long>(std::floor(e.points[i].x() / cell)),
                                    static_cast<long>(std::floor(e.points[i].y() / cell))};
    const auto [it, inserted] = worst_in_cell.emplace(key, i);
    // Moving points win a cell over static ones; else the larger distance does.
    const std::size_t j = it->second;
    if (!inserted && (e.moving[i] > e.moving[j] || (e.moving[i] == e.moving[j] && e.distance[i] > e.distance[j])))
      it->second = i;
  }
  std::vector<std::size_t> shown;
  for (const auto& [key, i] : worst_in_cell) shown.push_back(i);

  viz::Figure figure;
  figure.title = "Map accuracy against the true surfaces";
  figure.subtitle = subtitle;
  figure.columns = 2;
  figure.column_weights = {2.2, 1.0};
  figure.legend = {
      {"on traffic's paths (moving objects)", kMovingPoints, viz::LineStyle::None, viz::MarkerStyle::Square},
      {"worst areas", kWorstArea, viz::LineStyle::Solid, viz::MarkerStyle::None}};
  viz::ScenePanel top;
  top.title = "from above: per cell the point farthest from the true surface";
  auto [fixed, moved] = errorLayers(e, shown, 2.5f);
  top.clouds.push_back(std::move(fixed));
  if (!moved.points.empty()) top.clouds.push_back(std::move(moved));
  const double z_top = box.max().z() + 1.0;
  for (const auto& [lo, hi] : e.worst_areas) top.polylines.push_back({rectangle(lo, hi, z_top), kWorstArea, 3.f});
  top.color_scale = distanceScale(e);
  top.camera.kind = viz::Camera::Kind::BirdsEye;
  figure.panels.push_back(std::move(top));

  viz::ChartPanel histogram;
  histogram.title = "distances of the static points";
  histogram.x_axis.label = "distance to the true surface [m]";
  histogram.y_axis.label = "share of the static points [%]";
  constexpr int kBins = 40;
  const double width = e.scale_max / kBins;
  std::vector<double> counts(kBins, 0);
  std::size_t total = 0, past = 0;
  for (std::size_t i = 0; i < e.points.size(); ++i) {
    if (e.moving[i]) continue;
    ++total;
    const auto bin = static_cast<std::size_t>(e.distance[i] / width);
    if (bin < kBins)
      counts[bin] += 1;
    else
      ++past;
  }
  Series bars;
  bars.kind = Series::Kind::Bars;
  bars.color = {0.25f, 0.45f, 0.75f};
  bars.width = static_cast<float>(0.9 * width);
  for (int b = 0; b < kBins; ++b) {
    bars.x.push_back((b + 0.5) * width);
    bars.y.push_back(total ? 100.0 * counts[b] / static_cast<double>(total) : 0.0);
  }
  const double peak = *std::max_element(bars.y.begin(), bars.y.end());
  histogram.series.push_back(std::move(bars));
  Series radius = line({e.radius, e.radius}, {0.0, std::max(peak, 1.0)}, kWorstArea, 2.f);
  radius.line = viz::LineStyle::Dashed;
  histogram.series.push_back(std::move(radius));
  histogram.x_axis.range = std::make_pair(0.0, e.scale_max);
  histogram.notes.push_back(formatValue("dashed: the completeness radius, %.2f m", e.radius));
  if (past) histogram.notes.push_back(formatValue("%.1f %% of the points lie beyond the axis", 100.0 * past / total));
  figure.panels.push_back(std::move(histogram));
  return figure;
}

viz::Figure worstAreasFigure(const MapErrors& e, const std::string& subtitle) {
  checkMapErrors(e);
  if (e.worst_areas.empty()) throw Error("worst areas figure: no areas");
  viz::Figure figure;
  figure.title = "The worst areas of the map, close up";
  figure.subtitle = subtitle;
  const std::size_t areas = std::min<std::size_t>(4, e.worst_areas.size());
  figure.columns = areas > 1 ? 2 : 1;
  figure.legend = {
      {"on traffic's paths (moving objects)", kMovingPoints, viz::LineStyle::None, viz::MarkerStyle::Square}};
  for (std::size_t k = 0; k < areas; ++k) {
    const auto& [lo, hi] = e.worst_areas[k];
    std::vector<std::size_t> inside;
    Eigen::AlignedBox3f box;
    for (std::size_t i = 0; i < e.points.size(); ++i) {
      const Eigen::Vector3f& p = e.points[i];
      if (p.x() >= lo.x() && p.x() < hi.x() && p.y() >= lo.y() && p.y() < hi.y()) inside.push_back(i), box.extend(p);
    }
    if (inside.empty()) continue;
    viz::ScenePanel panel;
    panel.title = std::to_string(k + 1) + ". " + formatValue("x %.0f", lo.x()) + formatValue("..%.0f m, ", hi.x()) +
                  formatValue("y %.0f", lo.y()) + formatValue("..%.0f m", hi.y());
    auto [fixed, moved] = errorLayers(e, inside, 4.f);
    panel.clouds.push_back(std::move(fixed));
    if (!moved.points.empty()) panel.clouds.push_back(std::move(moved));
    panel.color_scale = distanceScale(e);
    panel.camera.kind = viz::Camera::Kind::Perspective;
    panel.camera.bounds = std::make_pair(box.min().cast<double>(), box.max().cast<double>());
    panel.scale_bar = false;
    figure.panels.push_back(std::move(panel));
  }
  return figure;
}

}  // namespace lidarloc::plots
