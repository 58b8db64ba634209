// Every figure rendered headless (DISPLAY unset) and checked in the PNG it writes:
// size, not blank, and the reference and estimate colours where the data puts them.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <cstdlib>
#include <memory>
#include <tuple>

#include "pipeline/common/error.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "plots/figures.h"
#include "plots/sweep_figures.h"
#include "tests/test_support.h"
#include "viz/offscreen.h"
#include "viz/palette.h"

namespace lidarloc {
namespace {

using plots::PoseSeries;
using viz::Color;
using viz::FigureLayout;
using viz::Image;

// One renderer for the whole suite: creating the context is the slow part.
viz::OffscreenRenderer& renderer() {
  static std::unique_ptr<viz::OffscreenRenderer> r = [] {
    ::unsetenv("DISPLAY");
    return std::make_unique<viz::OffscreenRenderer>();
  }();
  return *r;
}

// The running test's scratch folder, emptied once per test.
const std::filesystem::path& scratch() {
  static std::string test_name;
  static std::filesystem::path dir;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = std::string(info->test_suite_name()) + "." + info->name();
  if (name != test_name) {
    test_name = name;
    dir = test::scratchDir();
  }
  return dir;
}

// Renders a figure to <scratch>/<name>.png, reads the PNG back and returns it.
Image renderAndRead(const viz::Figure& figure, const std::string& name, FigureLayout& layout,
                    viz::ImageSize size = {}) {
  const std::filesystem::path png = scratch() / (name + ".png");
  renderer().writePng(figure, png, size, &layout);
  return viz::readPng(png);
}

bool close(const Color& a, const Color& b, float tolerance) {
  return std::abs(a.r - b.r) <= tolerance && std::abs(a.g - b.g) <= tolerance && std::abs(a.b - b.b) <= tolerance;
}

// Whether a pixel within radius of p has colour c.
bool colorNear(const Image& image, const Eigen::Vector2d& p, const Color& c, int radius = 3, float tolerance = 0.12f) {
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      const int x = static_cast<int>(std::lround(p.x())) + dx, y = static_cast<int>(std::lround(p.y())) + dy;
      if (x >= 0 && y >= 0 && x < image.width && y < image.height && close(image.at(x, y), c, tolerance)) return true;
    }
  return false;
}

std::size_t countColor(const Image& image, const viz::PixelRect& r, const Color& c, float tolerance = 0.12f) {
  std::size_t n = 0;
  for (int y = std::max(0, int(r.y)); y < std::min(image.height, int(r.y + r.height)); ++y)
    for (int x = std::max(0, int(r.x)); x < std::min(image.width, int(r.x + r.width)); ++x)
      n += close(image.at(x, y), c, tolerance);
  return n;
}

// Not blank: many distinct colours and a good share of non-background pixels.
void expectNotBlank(const Image& image) {
  std::size_t ink = 0;
  for (int y = 0; y < image.height; y += 2)
    for (int x = 0; x < image.width; x += 2) ink += !close(image.at(x, y), {1, 1, 1}, 0.02f);
  EXPECT_GT(ink, static_cast<std::size_t>(image.width * image.height / 4 / 100)) << "almost all white";
}

// A 30 s drive at 10 Hz: gentle S-curves and a hill, so that every component moves.
PoseSeries referenceDrive() {
  PoseSeries t;
  t.name = "reference";
  Eigen::Vector3d position(5, -3, 0);
  double yaw = 0.3;
  for (int i = 0; i < 300; ++i) {
    const double time = 100.0 + 0.1 * i;
    yaw += 0.1 * 0.25 * std::sin(0.04 * i);
    const double pitch = 0.05 * std::cos(0.03 * i), roll = 0.02 * std::sin(0.05 * i);
    position +=
        0.1 * 9.0 * Eigen::Vector3d(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
    t.times.push_back(time);
    t.poses.push_back(makePose(position, RollPitchYaw{roll, pitch, yaw}));
  }
  return t;
}

// The reference moved by a fixed offset and turned by a fixed rotation (degrees), as
// a method's estimate: far enough apart that every curve shows in every panel.
PoseSeries offsetCopy(const PoseSeries& reference, const std::string& name, const Eigen::Vector3d& offset,
                      const Eigen::Vector3d& rpy_deg) {
  PoseSeries t = reference;
  t.name = name;
  const Eigen::Matrix3d turn =
      rotationFromRPY({rpy_deg.x() * M_PI / 180, rpy_deg.y() * M_PI / 180, rpy_deg.z() * M_PI / 180});
  for (Pose& p : t.poses) {
    p.translation() += offset;
    p.linear() = turn * p.linear();
  }
  return t;
}

double distanceToPolyline(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& line) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector2d d = line[i + 1] - line[i];
    const double t = d.squaredNorm() > 0 ? std::clamp((p - line[i]).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (line[i] + t * d - p).norm());
  }
  return best;
}

// Curves drawn in order, each over the ones before, as pixel polylines: checks each
// curve's colour at every `step`-th point where no later curve passes close by.
void expectCurveColors(const Image& image, const std::vector<std::vector<Eigen::Vector2d>>& curves,
                       const std::vector<Color>& colors, std::size_t step, const std::string& where) {
  for (std::size_t k = 0; k < curves.size(); ++k) {
    std::size_t checked = 0;
    for (std::size_t i = step / 2; i < curves[k].size(); i += step) {
      bool covered = false;
      for (std::size_t j = k + 1; j < curves.size(); ++j)
        covered = covered || distanceToPolyline(curves[k][i], curves[j]) < 9;
      if (covered) continue;
      ++checked;
      EXPECT_TRUE(colorNear(image, curves[k][i], colors[k], 3)) << where << ", curve " << k << " point " << i;
    }
    EXPECT_GE(checked, 3u) << where << ", curve " << k << ": too few visible points to check";
  }
}

class Figures : public ::testing::Test {
 protected:
  PoseSeries reference = referenceDrive();
  PoseSeries icp = offsetCopy(reference, "icp", {22, -28, 1.2}, {2.5, 2.5, 12});
  PoseSeries gicp = offsetCopy(reference, "gicp", {-22, 28, -1.2}, {-2.5, -2.5, -12});
  plots::MethodColors colors{{"icp", "gicp"}};
  std::vector<PoseSeries> estimates{icp, gicp};
  Color ref_color = viz::referenceColor();
  Color icp_color = viz::methodColor(0);
  Color gicp_color = viz::methodColor(1);
};

TEST_F(Figures, PathInThePlanes) {
  FigureLayout layout;
  const Image image =
      renderAndRead(plots::pathFigure(reference, estimates, colors, "synthetic drive"), "01_path", layout);
  EXPECT_EQ(image.width, 1600);
  EXPECT_EQ(image.height, 1000);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);
  // Each curve's colour along its own path, in both planes.
  for (int panel = 0; panel < 2; ++panel) {
    const int vertical = panel == 0 ? 1 : 2;
    const viz::PlotArea& area = *layout.panels[panel].plot;
    std::vector<std::vector<Eigen::Vector2d>> curves;
    for (const PoseSeries* t : {&reference, &icp, &gicp}) {
      curves.emplace_back();
      for (const Pose& p : t->poses)
        curves.back().push_back(area.toPixel(p.translation().x(), p.translation()[vertical]));
    }
    expectCurveColors(image, curves, {ref_color, icp_color, gicp_color}, 20, "panel " + std::to_string(panel));
  }
  // The x-y plane keeps a metre the same length on both axes.
  const viz::PlotArea& xy = *layout.panels[0].plot;
  EXPECT_NEAR((xy.x_max - xy.x_min) / xy.rect.width, (xy.y_max - xy.y_min) / xy.rect.height, 1e-6);
}

TEST_F(Figures, PathShowsLoopClosuresFromAbove) {
  PoseSeries slam = icp;
  slam.name = "icp";
  slam.loops = {{260, 40}};
  const viz::Figure with_loops = plots::pathFigure(reference, {slam}, colors, "synthetic drive");
  const bool named = std::any_of(with_loops.legend.begin(), with_loops.legend.end(),
                                 [](const viz::LegendEntry& e) { return e.label == "icp: 1 loop closure"; });
  EXPECT_TRUE(named) << "no legend entry for the loop closures";
  // Along the line between the two poses, away from the paths: the estimate's colour
  // where the loop is drawn, and not without it.
  auto shareAlongTheLoop = [&](const viz::Figure& figure, const std::string& name) {
    FigureLayout layout;
    const Image image = renderAndRead(figure, name, layout);
    const viz::PlotArea& xy = *layout.panels[0].plot;
    const Eigen::Vector3d a = slam.poses[260].translation(), b = slam.poses[40].translation();
    int hits = 0, samples = 0;
    for (double t = 0.2; t <= 0.8; t += 0.02, ++samples) {
      const Eigen::Vector3d p = a + t * (b - a);
      hits += colorNear(image, xy.toPixel(p.x(), p.y()), icp_color, 2);
    }
    return static_cast<double>(hits) / samples;
  };
  EXPECT_GT(shareAlongTheLoop(with_loops, "01_path_loops"), 0.6);
  slam.loops.clear();
  EXPECT_LT(shareAlongTheLoop(plots::pathFigure(reference, {slam}, colors, "synthetic drive"), "01_path_no_loops"),
            0.2);
  slam.loops = {{260, 300}};
  EXPECT_THROW(plots::pathFigure(reference, {slam}, colors, "synthetic drive"), Error);
}

TEST_F(Figures, TimeSeriesFigures) {
  struct Case {
    viz::Figure figure;
    std::string name;
    std::function<double(const Pose&, int)> component;
  };
  const auto rpy = [](const Pose& p, int k) {
    const RollPitchYaw a = rpyFromRotation(p.linear());
    return (k == 0 ? a.roll : k == 1 ? a.pitch : a.yaw) * 180 / M_PI;
  };
  const auto quat = [](const Pose& p, int k) {
    const Eigen::Quaterniond q = quaternionOf(p);
    return k == 0 ? q.w() : k == 1 ? q.x() : k == 2 ? q.y() : q.z();
  };
  std::vector<Case> cases;
  cases.push_back({plots::positionFigure(reference, estimates, colors, "synthetic"), "02_position",
                   [](const Pose& p, int k) { return p.translation()[k]; }});
  cases.push_back({plots::orientationFigure(reference, estimates, colors, "synthetic"), "03_orientation", rpy});
  cases.push_back({plots::quaternionFigure(reference, estimates, colors, "synthetic"), "04_quaternion", quat});
  for (const Case& c : cases) {
    FigureLayout layout;
    const Image image = renderAndRead(c.figure, c.name, layout);
    expectNotBlank(image);
    ASSERT_EQ(layout.panels.size(), c.figure.panels.size());
    for (std::size_t panel = 0; panel < layout.panels.size(); ++panel) {
      const viz::PlotArea& area = *layout.panels[panel].plot;
      std::vector<std::vector<Eigen::Vector2d>> curves;
      for (const PoseSeries* t : {&reference, &icp, &gicp}) {
        curves.emplace_back();
        for (std::size_t i = 0; i < t->poses.size(); ++i)
          curves.back().push_back(area.toPixel(t->times[i] - reference.times[0], c.component(t->poses[i], panel)));
      }
      expectCurveColors(image, curves, {ref_color, icp_color, gicp_color}, 15,
                        c.name + " panel " + std::to_string(panel));
    }
  }
}

TEST_F(Figures, AxisErrorsOverTime) {
  std::vector<plots::MethodErrors> errors(2);
  for (int m = 0; m < 2; ++m) {
    errors[m].method = m == 0 ? "icp" : "gicp";
    for (std::size_t i = 0; i < reference.times.size(); ++i) {
      const double t = 0.1 * i, sign = m == 0 ? 1 : -1;
      errors[m].times.push_back(reference.times[i]);
      errors[m].translation.push_back(sign * Eigen::Vector3d(0.5 + 0.1 * t, 0.3 * std::sin(t), 0.2 + 0.01 * t));
      errors[m].rotation.push_back(sign * Eigen::Vector3d(0.01, 0.02 * std::cos(t), 0.001 * t));
    }
  }
  FigureLayout layout;
  const Image image = renderAndRead(plots::axisErrorFigure(errors, colors, "synthetic"), "05_axis_error", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 6u);
  for (std::size_t panel = 0; panel < 6; ++panel) {
    const int axis = static_cast<int>(panel / 2);
    const bool rotation = panel % 2 == 1;
    const viz::PlotArea& area = *layout.panels[panel].plot;
    std::vector<std::vector<Eigen::Vector2d>> curves;
    for (const auto& e : errors) {
      curves.emplace_back();
      for (std::size_t i = 0; i < e.times.size(); ++i) {
        const double v = rotation ? e.rotation[i][axis] * 180 / M_PI : e.translation[i][axis];
        curves.back().push_back(area.toPixel(e.times[i] - e.times[0], v));
      }
    }
    expectCurveColors(image, curves, {icp_color, gicp_color}, 15, "panel " + std::to_string(panel));
  }
}

TEST_F(Figures, VehicleFrameErrorsOverTime) {
  std::vector<plots::MethodErrors> errors(2);
  for (int m = 0; m < 2; ++m) {
    errors[m].method = m == 0 ? "icp" : "gicp";
    for (std::size_t i = 0; i < reference.times.size(); ++i) {
      const double t = 0.1 * i, sign = m == 0 ? 1 : -0.5;  // different norms too
      errors[m].times.push_back(reference.times[i]);
      errors[m].vehicle_translation.push_back(sign * Eigen::Vector3d(0.4 + 0.1 * t, 0.2 * std::sin(t), 0.05));
      errors[m].rotation.push_back(sign * Eigen::Vector3d(0.01, 0.02, 0.002 * t));
    }
  }
  FigureLayout layout;
  const Image image = renderAndRead(plots::vehicleErrorFigure(errors, colors, "synthetic"), "12_vehicle_error", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 4u);
  for (std::size_t panel = 0; panel < 4; ++panel) {
    const viz::PlotArea& area = *layout.panels[panel].plot;
    std::vector<std::vector<Eigen::Vector2d>> curves;
    for (const auto& e : errors) {
      curves.emplace_back();
      for (std::size_t i = 0; i < e.times.size(); ++i) {
        const Eigen::Vector3d& d = e.vehicle_translation[i];
        const double v = panel == 0 ? d.norm() : panel == 1 ? e.rotation[i].z() * 180 / M_PI : d[panel - 2];
        curves.back().push_back(area.toPixel(e.times[i] - e.times[0], v));
      }
    }
    expectCurveColors(image, curves, {icp_color, gicp_color}, 15, "panel " + std::to_string(panel));
  }
}

TEST_F(Figures, PathColouredByErrorOnEachMethodsOwnScale) {
  // A method that diverged (metres off) next to one a few centimetres off: each keeps
  // the full colour range of its own errors.
  std::vector<plots::MethodErrors> errors(2);
  errors[0].method = "icp";
  errors[1].method = "gicp";
  for (std::size_t i = 0; i < reference.poses.size(); ++i)
    for (std::size_t m = 0; m < 2; ++m) {
      errors[m].times.push_back(reference.times[i]);
      errors[m].positions.push_back(reference.poses[i].translation());
      errors[m].ate.push_back((m == 0 ? 1.0 : 0.0004) * i);
    }
  const viz::Figure figure = plots::ateFigure(reference, errors, colors, "synthetic");
  ASSERT_EQ(figure.panels.size(), 2u);
  for (std::size_t m = 0; m < 2; ++m) {
    const auto& chart = std::get<viz::ChartPanel>(figure.panels[m]);
    ASSERT_TRUE(chart.color_scale && chart.color_scale->range);
    EXPECT_DOUBLE_EQ(chart.color_scale->range->second, errors[m].ate.back()) << errors[m].method;
  }
}

TEST_F(Figures, PathColouredByError) {
  // icp's error grows along the drive; its path is drawn in the colour of its error.
  plots::MethodErrors e;
  e.method = "icp";
  for (std::size_t i = 0; i < reference.poses.size(); ++i) {
    e.times.push_back(reference.times[i]);
    e.positions.push_back(icp.poses[i].translation());
    e.ate.push_back(0.02 * i);
  }
  FigureLayout layout;
  const Image image = renderAndRead(plots::ateFigure(reference, {e}, colors, "synthetic"), "06_ate", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 1u);
  const viz::PlotArea& area = *layout.panels[0].plot;
  for (std::size_t i = 10; i < e.positions.size(); i += 40) {
    const Color expected = viz::mapColor(viz::ColorMap::Plasma, e.ate[i] / e.ate.back());
    EXPECT_TRUE(colorNear(image, area.toPixel(e.positions[i].x(), e.positions[i].y()), expected, 3, 0.1f))
        << "frame " << i;
    const Eigen::Vector3d r = reference.poses[i].translation();
    EXPECT_TRUE(colorNear(image, area.toPixel(r.x(), r.y()), ref_color, 2)) << "reference, frame " << i;
  }
  // The colour bar shows the whole scale, low to high.
  EXPECT_GT(countColor(image, layout.panels[0].viewport, viz::mapColor(viz::ColorMap::Plasma, 0.0), 0.04f), 50u);
  EXPECT_GT(countColor(image, layout.panels[0].viewport, viz::mapColor(viz::ColorMap::Plasma, 1.0), 0.04f), 50u);
}

TEST_F(Figures, DriftAgainstSegmentLength) {
  std::vector<plots::DriftCurve> curves(2);
  for (int m = 0; m < 2; ++m) {
    curves[m].method = m == 0 ? "icp" : "gicp";
    for (int k = 1; k <= 8; ++k) {
      curves[m].lengths.push_back(100.0 * k);
      curves[m].translation_percent.push_back(m == 0 ? 1.0 + 0.1 * k : 3.0 - 0.2 * k);
      curves[m].rotation_deg_per_100m.push_back(m == 0 ? 0.5 : 0.1 + 0.03 * k);
    }
  }
  FigureLayout layout;
  const Image image = renderAndRead(plots::driftFigure(curves, colors, "synthetic"), "07_drift", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);
  for (int panel = 0; panel < 2; ++panel) {
    const viz::PlotArea& area = *layout.panels[panel].plot;
    EXPECT_DOUBLE_EQ(area.y_min, 0.0) << "drift axes start at zero";
    for (std::size_t m = 0; m < 2; ++m)
      for (std::size_t k = 0; k < 8; ++k) {
        const double v = panel == 0 ? curves[m].translation_percent[k] : curves[m].rotation_deg_per_100m[k];
        EXPECT_TRUE(colorNear(image, area.toPixel(curves[m].lengths[k], v), m == 0 ? icp_color : gicp_color, 3))
            << "panel " << panel << " method " << m << " length " << curves[m].lengths[k];
      }
  }
}

TEST_F(Figures, MethodComparisonBars) {
  const std::vector<plots::MethodSummary> summaries = {{"icp", 0.8, 12.5}, {"gicp", 0.3, 4.0}};
  FigureLayout layout;
  const Image image = renderAndRead(plots::comparisonFigure(summaries, colors, "synthetic"), "08_comparison", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);
  for (int panel = 0; panel < 2; ++panel) {
    const viz::PlotArea& area = *layout.panels[panel].plot;
    for (std::size_t m = 0; m < 2; ++m) {
      const double value = panel == 0 ? summaries[m].ate_rmse : *summaries[m].hz;
      const Color c = m == 0 ? icp_color : gicp_color;
      // Filled up to its value, white just above it.
      EXPECT_TRUE(colorNear(image, area.toPixel(m, 0.5 * value), c, 0)) << panel << " " << m;
      EXPECT_TRUE(colorNear(image, area.toPixel(m + 0.2, 0.97 * value), c, 0)) << panel << " " << m;
      const Eigen::Vector2d above = area.toPixel(m + 0.2, value) - Eigen::Vector2d(0, 3);
      EXPECT_TRUE(colorNear(image, above, {1, 1, 1}, 0, 0.05f)) << panel << " " << m;
    }
  }
}

// A sweep where one parameter set diverged (ATE 40-60 m) beside two that work (1-3 cm):
// the ATE axis turns logarithmic, and the two working boxes lie far apart.
std::vector<plots::SweepCell> sweepWithADivergedSet() {
  std::vector<plots::SweepCell> cells;
  auto add = [&](const std::string& method, double voxel, double ate, double hz) {
    plots::SweepCell c;
    c.method = method;
    c.parameter_set = method == "lidarloc" ? "voxel_size=" + std::to_string(voxel).substr(0, 3) : "defaults";
    if (method == "lidarloc") c.parameters = {{"voxel_size", voxel}, {"max_range", voxel > 1.2 ? 60.0 : 100.0}};
    c.ok = true;
    c.ate_rmse_m = ate;
    c.drift_t_percent = std::nan("");
    c.hz = hz;
    cells.push_back(c);
  };
  for (double ate : {0.010, 0.012, 0.014}) add("lidarloc", 1.0, ate, 40);
  for (double ate : {0.020, 0.024, 0.028}) add("lidarloc", 1.5, ate, 60);
  for (double ate : {40.0, 50.0, 60.0}) add("pcl-gicp", 0, ate, 8);
  return cells;
}

TEST_F(Figures, SweepBoxPlotsStayReadableWhenOneSetDiverges) {
  const auto cells = sweepWithADivergedSet();
  FigureLayout layout;
  const Image image = renderAndRead(plots::sweepBoxFigure(cells, "synthetic"), "sweep_box", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);  // ATE and rate: no drift in these cells
  const viz::PlotArea& ate = *layout.panels[0].plot;
  const Color lidarloc = viz::methodColor(0), gicp = viz::methodColor(1);
  // Each median where the log axis puts it (its foot, 0, at 0.01 m), in its method's colour.
  const auto onAxis = [](double v) { return std::log10(v) + 2; };
  const std::vector<std::pair<double, double>> medians = {{0, 0.012}, {1, 0.024}, {2, 50}};
  for (std::size_t i = 0; i < medians.size(); ++i)
    EXPECT_TRUE(colorNear(image, ate.toPixel(medians[i].first, onAxis(medians[i].second)), i < 2 ? lidarloc : gicp, 2))
        << i;
  const double apart = ate.toPixel(0, onAxis(0.012)).y() - ate.toPixel(1, onAxis(0.024)).y();
  EXPECT_GT(apart, 15) << "the working sets' medians lie " << apart << " px apart";
}

TEST_F(Figures, SweepSensitivityAndHeatMap) {
  const auto cells = sweepWithADivergedSet();
  FigureLayout layout;
  const Image curves =
      renderAndRead(plots::sweepSensitivityFigure(cells, "voxel_size", "synthetic"), "sweep_sensitivity", layout);
  ASSERT_GE(layout.panels.size(), 1u);
  const viz::PlotArea& ate = *layout.panels[0].plot;
  // The median and the 10th and 90th percentiles of each voxel size.
  for (const auto& [voxel, median, p10, p90] : std::vector<std::tuple<double, double, double, double>>{
           {1.0, 0.012, 0.0104, 0.0136}, {1.5, 0.024, 0.0208, 0.0272}})
    for (double v : {median, p10, p90})
      EXPECT_TRUE(colorNear(curves, ate.toPixel(voxel, v), viz::methodColor(0), 3)) << voxel << " " << v;

  // Two parameters varied: a square per pair, coloured on the scale from the lowest
  // median (viridis' dark end) to the highest (its yellow end).
  const Image heat = renderAndRead(plots::sweepHeatMapFigure(cells, "lidarloc", "max_range", "voxel_size", "synthetic"),
                                   "sweep_heat_map", layout);
  const viz::PlotArea& grid = *layout.panels[0].plot;
  EXPECT_TRUE(colorNear(heat, grid.toPixel(1, 0), viz::mapColor(viz::ColorMap::Viridis, 0), 2));
  EXPECT_TRUE(colorNear(heat, grid.toPixel(0, 1), viz::mapColor(viz::ColorMap::Viridis, 1), 2));
  EXPECT_TRUE(colorNear(heat, grid.toPixel(0.1, 0.1), {1, 1, 1}, 0, 0.02f));  // no cell of max_range 60, voxel 1.0
}

// ------------------------------------------------- one method diverged (issue 31)
// The note colour of chart_builder: a dark red, counted in a panel's top left corner.
const Color kNoteColor{0.75f, 0.1f, 0.1f};

std::size_t notePixels(const Image& image, const viz::PlotArea& area) {
  const viz::PixelRect corner{area.rect.x, area.rect.y, area.rect.width * 0.6, 60};
  return countColor(image, corner, kNoteColor, 0.15f);
}

TEST_F(Figures, DriftOfMethodsThatWorkStaysApartBesideOneThatDiverged) {
  // Two methods at 0.07-0.1 % and 1.9-2.1 %, one at 100-110 %.
  std::vector<plots::DriftCurve> curves(3);
  const double levels[3] = {0.07, 1.9, 100};
  for (int m = 0; m < 3; ++m) {
    curves[m].method = m == 0 ? "icp" : m == 1 ? "gicp" : "voxel-icp";
    for (int k = 1; k <= 8; ++k) {
      curves[m].lengths.push_back(100.0 * k);
      curves[m].translation_percent.push_back(levels[m] * (1 + 0.0125 * k));
      curves[m].rotation_deg_per_100m.push_back(levels[m] * 0.5);
    }
  }
  const plots::MethodColors three{{"icp", "gicp", "voxel-icp"}};
  FigureLayout layout;
  const Image image = renderAndRead(plots::driftFigure(curves, three, "synthetic"), "07_drift_diverged", layout);
  const viz::PlotArea& area = *layout.panels[0].plot;
  // A log axis, its foot at 0.01 %: each curve where log10 puts it, in its colour.
  const auto onAxis = [](double v) { return std::log10(v) + 2; };
  for (int m = 0; m < 3; ++m)
    EXPECT_TRUE(
        colorNear(image, area.toPixel(400, onAxis(curves[m].translation_percent[3])), three.color(curves[m].method), 3))
        << curves[m].method;
  const double apart = area.toPixel(400, onAxis(curves[0].translation_percent[3])).y() -
                       area.toPixel(400, onAxis(curves[1].translation_percent[3])).y();
  EXPECT_GT(apart, 40) << "the two working methods lie " << apart << " px apart";
}

TEST_F(Figures, ComparisonBarsOfMethodsThatWorkStayApartBesideOneThatDiverged) {
  const std::vector<plots::MethodSummary> summaries = {
      {"icp", 0.096, 40.0}, {"gicp", 0.834, 8.0}, {"voxel-icp", 80.0, 9.0}};
  const plots::MethodColors three{{"icp", "gicp", "voxel-icp"}};
  FigureLayout layout;
  const Image image =
      renderAndRead(plots::comparisonFigure(summaries, three, "synthetic"), "08_comparison_diverged", layout);
  const viz::PlotArea& ate = *layout.panels[0].plot;
  // Bars rise from the log axis' foot (0.01 m) to their value, and end there.
  const auto onAxis = [](double v) { return std::log10(v) + 2; };
  std::vector<double> tops;
  for (std::size_t m = 0; m < 3; ++m) {
    const Color c = three.color(summaries[m].method);
    EXPECT_TRUE(colorNear(image, ate.toPixel(m, 0.5 * onAxis(summaries[m].ate_rmse)), c, 0)) << m;
    const Eigen::Vector2d above = ate.toPixel(m + 0.27, onAxis(summaries[m].ate_rmse)) - Eigen::Vector2d(0, 3);
    EXPECT_FALSE(colorNear(image, above, c, 0)) << m;
    tops.push_back(ate.toPixel(m, onAxis(summaries[m].ate_rmse)).y());
  }
  EXPECT_GT(tops[0] - tops[1], 40) << "lidarloc's and NDT's bars differ by " << tops[0] - tops[1] << " px";
}

TEST_F(Figures, APathThatLeavesItsPanelSaysSo) {
  // voxel-icp's estimate runs 600 m away from a drive of about 250 m.
  std::vector<plots::MethodErrors> errors(2);
  errors[0].method = "icp";
  errors[1].method = "voxel-icp";
  for (std::size_t i = 0; i < reference.poses.size(); ++i)
    for (std::size_t m = 0; m < 2; ++m) {
      const Eigen::Vector3d off = m == 0 ? Eigen::Vector3d(0.2, 0, 0) : Eigen::Vector3d(2.0 * i, 0, 0);
      errors[m].times.push_back(reference.times[i]);
      errors[m].positions.push_back(reference.poses[i].translation() + off);
      errors[m].ate.push_back(off.norm());
    }
  const plots::MethodColors two{{"icp", "voxel-icp"}};
  const viz::Figure figure = plots::ateFigure(reference, errors, two, "synthetic");
  EXPECT_TRUE(std::get<viz::ChartPanel>(figure.panels[0]).notes.empty());
  const auto& diverged = std::get<viz::ChartPanel>(figure.panels[1]);
  ASSERT_EQ(diverged.notes.size(), 2u);
  EXPECT_EQ(diverged.notes[0], "estimate leaves the plot");
  EXPECT_NE(diverged.notes[1].find("ATE RMSE"), std::string::npos) << diverged.notes[1];
  FigureLayout layout;
  const Image image = renderAndRead(figure, "06_ate_diverged", layout);
  // The diverged panel keeps the reference's frame (its path fills the panel) and draws the note.
  const viz::PlotArea& area = *layout.panels[1].plot;
  const Eigen::Vector3d first = reference.poses.front().translation(), last = reference.poses.back().translation();
  EXPECT_GT((area.toPixel(first.x(), first.y()) - area.toPixel(last.x(), last.y())).norm(), area.rect.width * 0.4);
  EXPECT_GT(notePixels(image, area), 40u);
  EXPECT_LT(notePixels(image, *layout.panels[0].plot), 5u);
}

TEST_F(Figures, PositionsOfMethodsThatWorkStayReadableBesideOneThatDiverged) {
  // icp and gicp within metres of the reference; voxel-icp runs off to 3 km in x.
  PoseSeries near_icp = offsetCopy(reference, "icp", {7.5, -1.5, 0.2}, {0, 0, 0});
  PoseSeries near_gicp = offsetCopy(reference, "gicp", {-7.5, 1.5, -0.2}, {0, 0, 0});
  PoseSeries diverged = reference;
  diverged.name = "voxel-icp";
  for (std::size_t i = 0; i < diverged.poses.size(); ++i) diverged.poses[i].translation().x() += 10.0 * i;
  const plots::MethodColors three{{"icp", "gicp", "voxel-icp"}};
  const viz::Figure figure = plots::positionFigure(reference, {near_icp, near_gicp, diverged}, three, "synthetic");
  const auto& x_panel = std::get<viz::ChartPanel>(figure.panels[0]);
  ASSERT_EQ(x_panel.notes.size(), 1u);
  EXPECT_NE(x_panel.notes[0].find("voxel-icp leaves the plot (to "), std::string::npos) << x_panel.notes[0];
  EXPECT_TRUE(std::get<viz::ChartPanel>(figure.panels[1]).notes.empty());  // y: voxel-icp follows
  FigureLayout layout;
  const Image image = renderAndRead(figure, "02_position_diverged", layout);
  const viz::PlotArea& area = *layout.panels[0].plot;
  // icp's and gicp's x, 15 m apart, are drawn over 10 px apart (under 2 px on an axis
  // fitted to voxel-icp's 3 km), each in its colour.
  const double t = 15.0;
  const std::size_t i = 150;
  const Eigen::Vector2d a = area.toPixel(t, near_icp.poses[i].translation().x());
  const Eigen::Vector2d b = area.toPixel(t, near_gicp.poses[i].translation().x());
  EXPECT_GT(std::abs(a.y() - b.y()), 10);
  EXPECT_TRUE(colorNear(image, a, three.color("icp"), 3));
  EXPECT_TRUE(colorNear(image, b, three.color("gicp"), 3));
  EXPECT_GT(notePixels(image, area), 40u);
}

TEST_F(Figures, EmptyGridCellsAreWhite) {
  // Three panels in two columns leave the lower right cell empty.
  viz::Figure figure = plots::positionFigure(reference, estimates, colors, "synthetic");
  figure.columns = 2;
  FigureLayout layout;
  const Image image = renderAndRead(figure, "empty_cell", layout, {800, 500});
  ASSERT_EQ(layout.panels.size(), 3u);
  const viz::PixelRect& last = layout.panels[2].viewport;
  const int x = static_cast<int>(last.x + last.width * 1.5), y = static_cast<int>(last.y + last.height / 2);
  ASSERT_LT(x, image.width);
  EXPECT_TRUE(close(image.at(x, y), {1, 1, 1}, 0.01f));
}

// A street in the frame of the scan: two walls along x at y = +-8 m and a ground grid,
// sampled from `phase` (two scans never hit exactly the same points).
PointCloud streetScan(double phase) {
  PointCloud cloud;
  for (double x = -35 + phase; x <= 35; x += 0.5)
    for (double z = -1.5; z <= 4.01; z += 0.5)
      for (double y : {-8.0, 8.0}) cloud.points.emplace_back(x, y + 0.2 * std::sin(x), z);
  for (double x = -30 + phase; x <= 30; x += 1.0)
    for (double y = -7; y <= 7; y += 1.0) cloud.points.emplace_back(x, y, -1.7);
  cloud.intensity.assign(cloud.points.size(), 0.5f);
  return cloud;
}

TEST_F(Figures, ScansBeforeAndAfterAlignment) {
  const PointCloud target = streetScan(0);
  // The source scan saw the same street from 3 m further back, turned by 20 degrees.
  const Pose source_to_target = makePose(Eigen::Vector3d(-3, 1.0, 0), RollPitchYaw{0, 0, 20 * M_PI / 180});
  PointCloud source = streetScan(0.25);
  std::vector<Eigen::Vector3f> in_target_frame = source.points;
  for (auto& p : source.points) p = source_to_target.inverse().cast<float>() * p;
  FigureLayout layout;
  const Image image = renderAndRead(plots::alignmentFigure(target, source, source_to_target, "icp", "synthetic"),
                                    "09_alignment", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);
  const Color target_color = viz::scanColor(0), source_color = viz::scanColor(1);
  const viz::PlotArea& before = *layout.panels[0].plot;
  const viz::PlotArea& after = *layout.panels[1].plot;
  int source_seen_before = 0, source_on_walls_after = 0, target_seen_before = 0, checked = 0;
  for (std::size_t i = 0; i < source.points.size(); i += 5) {
    const Eigen::Vector3f aligned = in_target_frame[i];
    if (aligned.z() < 3.9f || std::abs(aligned.x()) > 25) continue;  // the walls' top rows, seen from above
    ++checked;
    const Eigen::Vector3f s = source.points[i];
    // Before: the source wall point lies where the source scan saw it.
    source_seen_before += colorNear(image, before.toPixel(s.x(), s.y()), source_color, 2);
    // After: moved onto the target's wall.
    source_on_walls_after += colorNear(image, after.toPixel(aligned.x(), aligned.y()), source_color, 2);
    target_seen_before += colorNear(image, before.toPixel(aligned.x(), aligned.y()), target_color, 2);
  }
  ASSERT_GT(checked, 30);
  EXPECT_GE(source_seen_before, checked * 9 / 10);
  EXPECT_GE(source_on_walls_after, checked * 9 / 10);
  EXPECT_GE(target_seen_before, checked * 8 / 10);
  EXPECT_GT(countColor(image, layout.panels[1].viewport, target_color, 0.1f), 500u);
}

// Scans of a world of pillars seen from each pose (points within 40 m, sensor frame).
std::vector<PointCloud> pillarScans(const std::vector<Pose>& poses) {
  std::vector<Eigen::Vector3d> world;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector2d base(-20 + 190.0 * ((i * 37) % 60) / 60.0, -20 + 230.0 * ((i * 23) % 60) / 60.0);
    for (int a = 0; a < 16; ++a)
      for (double z = -2; z <= 6; z += 0.4)
        world.emplace_back(base.x() + 1.2 * std::cos(a * M_PI / 8), base.y() + 1.2 * std::sin(a * M_PI / 8), z);
  }
  std::vector<PointCloud> scans;
  for (const Pose& pose : poses) {
    PointCloud scan;
    const Pose to_sensor = pose.inverse();
    for (const auto& w : world) {
      const Eigen::Vector3d p = to_sensor * w;
      if (p.norm() < 40) scan.points.push_back(p.cast<float>());
    }
    scan.intensity.assign(scan.points.size(), 1.f);
    scans.push_back(std::move(scan));
  }
  return scans;
}

TEST_F(Figures, MapsFromReferenceAndEstimatedPoses) {
  std::vector<Pose> every_tenth;
  PoseSeries ref_sub, est_sub;
  ref_sub.name = "reference";
  est_sub.name = "icp";
  for (std::size_t i = 0; i < reference.poses.size(); i += 10) {
    ref_sub.poses.push_back(reference.poses[i]);
    ref_sub.times.push_back(reference.times[i]);
    est_sub.poses.push_back(icp.poses[i]);
    est_sub.times.push_back(icp.times[i]);
  }
  const std::vector<PointCloud> scans = pillarScans(ref_sub.poses);
  std::vector<const PointCloud*> scan_ptrs;
  for (const auto& s : scans) scan_ptrs.push_back(&s);
  const auto ref_map = plots::accumulateMap(scan_ptrs, ref_sub.poses, 0.2, 40);
  const auto est_map = plots::accumulateMap(scan_ptrs, est_sub.poses, 0.2, 40);
  // Voxels keep one point each: the map of the right poses is smaller than the sum of its scans.
  std::size_t total = 0;
  for (const auto& s : scans) total += s.size();
  EXPECT_LT(ref_map.size(), total / 2);
  EXPECT_GT(est_map.size(), ref_map.size()) << "wrong poses smear the map";

  FigureLayout layout;
  const Image image =
      renderAndRead(plots::mapFigure(ref_map, est_map, ref_sub, est_sub, colors, "synthetic"), "10_map", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);
  for (int panel = 0; panel < 2; ++panel) {
    const viz::PlotArea& area = *layout.panels[panel].plot;
    std::vector<std::vector<Eigen::Vector2d>> curves(2);
    for (std::size_t i = 0; i < ref_sub.poses.size(); ++i) {
      curves[0].push_back(area.toPixel(ref_sub.poses[i].translation().x(), ref_sub.poses[i].translation().y()));
      curves[1].push_back(area.toPixel(est_sub.poses[i].translation().x(), est_sub.poses[i].translation().y()));
    }
    expectCurveColors(image, curves, {ref_color, icp_color}, 3, "panel " + std::to_string(panel));
    // The map's points, coloured by height: the low and the high end of the scale.
    EXPECT_GT(countColor(image, layout.panels[panel].viewport, viz::mapColor(viz::ColorMap::Viridis, 1.0), 0.08f),
              100u);
    EXPECT_GT(countColor(image, layout.panels[panel].viewport, viz::mapColor(viz::ColorMap::Viridis, 0.0), 0.08f),
              100u);
  }
}

TEST_F(Figures, TownFromAbove) {
  // Ground, and three buildings as boxes, each a colour; the route runs between them.
  plots::ColoredMesh town;
  const auto box = [&](Eigen::Vector3f lo, Eigen::Vector3f hi, Color color) {
    const int base = static_cast<int>(town.vertices.size());
    for (int i = 0; i < 8; ++i)
      town.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
    const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    for (const auto& f : faces) {
      town.triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
      town.triangles.emplace_back(base + f[0], base + f[2], base + f[3]);
      town.triangle_colors.push_back(color);
      town.triangle_colors.push_back(color);
    }
  };
  const Color ground{0.85f, 0.85f, 0.82f}, building{0.55f, 0.62f, 0.75f};
  box({-100, -100, -0.2f}, {100, 100, 0}, ground);
  box({-60, 20, 0}, {-20, 60, 25}, building);
  box({20, 20, 0}, {60, 60, 12}, building);
  box({20, -60, 0}, {60, -20, 40}, building);
  std::vector<Eigen::Vector3d> route;
  for (double t = -80; t <= 80; t += 2) route.emplace_back(t, 0, 1.5);
  for (double t = 0; t <= 80; t += 2) route.emplace_back(80, t, 1.5);
  FigureLayout layout;
  const Image image = renderAndRead(plots::townFigure(town, route, "test", "synthetic"), "11_town", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 1u);
  const viz::PlotArea& area = *layout.panels[0].plot;
  for (std::size_t i = 5; i + 5 < route.size(); i += 10)
    EXPECT_TRUE(colorNear(image, area.toPixel(route[i].x(), route[i].y()), ref_color, 2)) << "route point " << i;
  // Roofs face the camera: lit, in the building's hue (blue above red and green).
  const Color roof = image.at(static_cast<int>(area.toPixel(-40, 40).x()), static_cast<int>(area.toPixel(-40, 40).y()));
  EXPECT_GT(roof.b, roof.r + 0.1f);
  const Color open_ground =
      image.at(static_cast<int>(area.toPixel(-40, -40).x()), static_cast<int>(area.toPixel(-40, -40).y()));
  EXPECT_NEAR(open_ground.r, open_ground.g, 0.05f);
  EXPECT_TRUE(colorNear(image, area.toPixel(route.front().x(), route.front().y()), viz::methodColor(2), 4)) << "start";
  EXPECT_TRUE(colorNear(image, area.toPixel(route.back().x(), route.back().y()), viz::methodColor(1), 4)) << "end";
}

TEST_F(Figures, PriorMapFromAboveWithTheLocalizedPath) {
  // Flat ground with a 10 m high roof over part of it; the ground under the roof is in
  // the map too, but a view from above sees only the roof.
  PointCloud map;
  for (double x = -45; x <= 145; x += 0.5)
    for (double y = -45; y <= 45; y += 0.5) {
      map.points.emplace_back(x, y, 0.f);
      if (x >= 20 && x < 40 && y >= 10 && y < 30) map.points.emplace_back(x, y, 10.f);
    }
  map.intensity.assign(map.points.size(), 0.f);
  const Eigen::Vector2d lo(-40, -40), hi(140, 44);
  const std::vector<Eigen::Vector3f> top = plots::topSurface(map, 0.5, lo, hi);
  std::size_t roof = 0;
  for (const auto& p : top) {
    EXPECT_TRUE(p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y());
    roof += p.z() > 5 ? 1 : 0;
    if (p.x() >= 20 && p.x() < 40 && p.y() >= 10 && p.y() < 30) {
      EXPECT_GT(p.z(), 5) << "ground under the roof";
    }
  }
  EXPECT_EQ(roof, 40u * 40u);

  // The estimate leaves the reference 4 m to the left halfway; one frame was flagged.
  PoseSeries truth, localized;
  truth.name = "reference";
  localized.name = "icp";
  for (int i = 0; i <= 100; ++i) {
    truth.poses.push_back(Pose(Eigen::Translation3d(i, 0, 0)));
    localized.poses.push_back(Pose(Eigen::Translation3d(i, i >= 50 ? 4 : 0, 0)));
    truth.times.push_back(i), localized.times.push_back(i);
  }
  const Eigen::Vector3d flagged = localized.poses[75].translation();
  FigureLayout layout;
  const Image image = renderAndRead(plots::priorMapFigure(top, 0.5, truth, localized, {flagged}, colors, "synthetic"),
                                    "13_prior_map", layout);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 1u);
  const viz::PlotArea& area = *layout.panels[0].plot;
  for (int i = 5; i < 100; i += 10) {
    if (i == 75) continue;
    EXPECT_TRUE(colorNear(image, area.toPixel(i, i >= 50 ? 4 : 0), icp_color, 2)) << "estimate at " << i;
    if (i >= 55) {
      EXPECT_TRUE(colorNear(image, area.toPixel(i, 0), ref_color, 2)) << "reference at " << i;
    }
  }
  EXPECT_TRUE(colorNear(image, area.toPixel(flagged.x(), flagged.y()), Color{0.9f, 0.1f, 0.1f}, 3)) << "flagged frame";
  // Ground and roof at the two ends of the height scale.
  EXPECT_GT(countColor(image, layout.panels[0].viewport, viz::mapColor(viz::ColorMap::Viridis, 1.0), 0.08f), 1000u);
  EXPECT_GT(countColor(image, layout.panels[0].viewport, viz::mapColor(viz::ColorMap::Viridis, 0.0), 0.08f), 1000u);
}

TEST(RealData, MapOfMulranKeyframes) {
  LIDARLOC_REQUIRE_SHARED(root, "mulran-kaist03");
  const Recording recording = Recording::open(root);
  PoseSeries reference, drifted;
  reference.name = "reference";
  drifted.name = "icp";
  std::vector<PointCloud> scans;
  for (std::size_t i = 0; i < recording.size(); ++i) {
    const Frame frame = recording.load(i);
    reference.times.push_back(frame.info.timestamp);
    reference.poses.push_back(*frame.info.ground_truth);
    // A yaw drift of 0.3 degrees per keyframe about the start.
    drifted.times.push_back(frame.info.timestamp);
    drifted.poses.push_back(Pose(Eigen::AngleAxisd(0.3 * i * M_PI / 180, Eigen::Vector3d::UnitZ())) *
                            *frame.info.ground_truth);
    scans.push_back(frame.cloud);
  }
  std::vector<const PointCloud*> ptrs;
  for (const auto& s : scans) ptrs.push_back(&s);
  const plots::MethodColors colors({"icp"});
  FigureLayout layout;
  const Image image = renderAndRead(plots::mapFigure(plots::accumulateMap(ptrs, reference.poses, 0.25, 60),
                                                     plots::accumulateMap(ptrs, drifted.poses, 0.25, 60), reference,
                                                     drifted, colors, "MulRan KAIST03 keyframes"),
                                    "10_map_mulran", layout);
  expectNotBlank(image);
  for (int panel = 0; panel < 2; ++panel) {
    const viz::PlotArea& area = *layout.panels[panel].plot;
    std::vector<std::vector<Eigen::Vector2d>> curves(2);
    for (std::size_t i = 0; i < reference.poses.size(); ++i) {
      curves[0].push_back(area.toPixel(reference.poses[i].translation().x(), reference.poses[i].translation().y()));
      curves[1].push_back(area.toPixel(drifted.poses[i].translation().x(), drifted.poses[i].translation().y()));
    }
    expectCurveColors(image, curves, {viz::referenceColor(), viz::methodColor(0)}, 1, "panel " + std::to_string(panel));
  }
  // Two consecutive keyframes aligned by the reference, as the alignment figure.
  const Pose source_to_target = reference.poses[5].inverse() * reference.poses[4];
  renderAndRead(
      plots::alignmentFigure(scans[5], scans[4], source_to_target, "reference", "MulRan KAIST03 keyframes 4-5"),
      "09_alignment_mulran", layout);
}

}  // namespace
}  // namespace lidarloc
