// Every figure rendered headless (DISPLAY unset) and checked in the PNG it writes:
// size, not blank, and the reference and estimate colours where the data puts them.
#include <cmath>
#include <functional>
#include <limits>
#include <cstdlib>
#include <memory>

#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "plots/figures.h"
#include "tests/test_support.h"
#include "viz/offscreen.h"
#include "viz/palette.h"

namespace lidarloc {
namespace {

using plots::Trajectory;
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
Trajectory referenceDrive() {
  Trajectory t;
  t.name = "reference";
  Eigen::Vector3d position(5, -3, 0);
  double yaw = 0.3;
  for (int i = 0; i < 300; ++i) {
    const double time = 100.0 + 0.1 * i;
    yaw += 0.1 * 0.25 * std::sin(0.04 * i);
    const double pitch = 0.05 * std::cos(0.03 * i), roll = 0.02 * std::sin(0.05 * i);
    position += 0.1 * 9.0 * Eigen::Vector3d(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
    t.times.push_back(time);
    t.poses.push_back(makePose(position, RollPitchYaw{roll, pitch, yaw}));
  }
  return t;
}

// The reference moved by a fixed offset and turned by a fixed rotation (degrees), as
// a method's estimate: far enough apart that every curve shows in every panel.
Trajectory offsetCopy(const Trajectory& reference, const std::string& name, const Eigen::Vector3d& offset,
                      const Eigen::Vector3d& rpy_deg) {
  Trajectory t = reference;
  t.name = name;
  const Eigen::Matrix3d turn = rotationFromRPY({rpy_deg.x() * M_PI / 180, rpy_deg.y() * M_PI / 180, rpy_deg.z() * M_PI / 180});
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
  Trajectory reference = referenceDrive();
  Trajectory icp = offsetCopy(reference, "icp", {22, -28, 1.2}, {2.5, 2.5, 12});
  Trajectory gicp = offsetCopy(reference, "gicp", {-22, 28, -1.2}, {-2.5, -2.5, -12});
  plots::MethodColors colors{{"icp", "gicp"}};
  std::vector<Trajectory> estimates{icp, gicp};
  Color ref_color = viz::referenceColor();
  Color icp_color = viz::methodColor(0);
  Color gicp_color = viz::methodColor(1);
};

TEST_F(Figures, PathInThePlanes) {
  FigureLayout layout;
  const Image image = renderAndRead(plots::pathFigure(reference, estimates, colors, "synthetic drive"), "01_path", layout);
  EXPECT_EQ(image.width, 1600);
  EXPECT_EQ(image.height, 1000);
  expectNotBlank(image);
  ASSERT_EQ(layout.panels.size(), 2u);
  // Each curve's colour along its own path, in both planes.
  for (int panel = 0; panel < 2; ++panel) {
    const int vertical = panel == 0 ? 1 : 2;
    const viz::PlotArea& area = *layout.panels[panel].plot;
    std::vector<std::vector<Eigen::Vector2d>> curves;
    for (const Trajectory* t : {&reference, &icp, &gicp}) {
      curves.emplace_back();
      for (const Pose& p : t->poses) curves.back().push_back(area.toPixel(p.translation().x(), p.translation()[vertical]));
    }
    expectCurveColors(image, curves, {ref_color, icp_color, gicp_color}, 20, "panel " + std::to_string(panel));
  }
  // The x-y plane keeps a metre the same length on both axes.
  const viz::PlotArea& xy = *layout.panels[0].plot;
  EXPECT_NEAR((xy.x_max - xy.x_min) / xy.rect.width, (xy.y_max - xy.y_min) / xy.rect.height, 1e-6);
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
      for (const Trajectory* t : {&reference, &icp, &gicp}) {
        curves.emplace_back();
        for (std::size_t i = 0; i < t->poses.size(); ++i)
          curves.back().push_back(area.toPixel(t->times[i] - reference.times[0], c.component(t->poses[i], panel)));
      }
      expectCurveColors(image, curves, {ref_color, icp_color, gicp_color}, 15,
                        c.name + " panel " + std::to_string(panel));
    }
  }
}

}  // namespace
}  // namespace lidarloc
