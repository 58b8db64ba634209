// Headless rendering performance (DISPLAY unset, OSMesa): one 3D render of a million
// points, and the whole `lidarloc report` of five methods over a 300-frame recording.
// Targets (issue 5): at most 2 s and 30 s.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "tests/synthetic_results.h"
#include "viz/image.h"
#include "viz/offscreen.h"

namespace lidarloc {
namespace {
namespace fs = std::filesystem;

void BM_Render3DMillionPoints(benchmark::State& state) {
  ::unsetenv("DISPLAY");
  viz::OffscreenRenderer renderer;
  // A city-block-sized cloud: ground with bumps and walls, coloured by height.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-100.f, 100.f), h(0.f, 20.f);
  viz::CloudLayer cloud;
  cloud.coloring = viz::CloudColoring::Height;
  for (int i = 0; i < 1000000; ++i) {
    const float x = u(rng), y = u(rng);
    cloud.points.emplace_back(x, y, i % 3 == 0 ? h(rng) : 0.3f * std::sin(0.2f * x) * std::cos(0.2f * y));
  }
  viz::ScenePanel panel;
  panel.title = "one million points";
  panel.clouds.push_back(std::move(cloud));
  panel.camera.kind = viz::Camera::Kind::Perspective;
  viz::Figure figure;
  figure.title = "3D render benchmark";
  figure.panels.push_back(std::move(panel));
  for (auto _ : state) {
    const std::string png = viz::encodePng(renderer.render(figure, {1600, 1000}));
    benchmark::DoNotOptimize(png.data());
  }
  state.counters["points"] = 1e6;
}
BENCHMARK(BM_Render3DMillionPoints)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// 300 frames of ~40k points and five methods' results, written once into the build tree.
fs::path reportInputs() {
  const fs::path root = fs::path(LIDARLOC_BENCH_BINARY_DIR) / "bench_report_inputs";
  if (fs::exists(root / "complete")) return root;
  fs::remove_all(root);
  const std::vector<Pose> drive = test::syntheticDrive(300);
  test::writeRecording(root / "recording", drive, test::pillarWorld(drive, 30));
  const char* methods[] = {"icp", "icp_point_to_plane", "gicp", "ndt", "odometry"};
  for (int m = 0; m < 5; ++m)
    test::writeRunFolder(root / "results", methods[m], test::driftedCopy(drive, 0.0004 * (m - 2), 1.0 + 0.01 * m),
                         1000.0, 20.0 + 30 * m);
  std::ofstream(root / "complete") << "ok\n";
  return root;
}

void BM_FullReport5Methods300Frames(benchmark::State& state) {
  ::unsetenv("DISPLAY");
  const fs::path inputs = reportInputs();
  const fs::path out = fs::path(LIDARLOC_BENCH_BINARY_DIR) / "bench_report";
  const std::string command = std::string(LIDARLOC_CLI) + " -q report " + (inputs / "results").string() + " --gt " +
                              (inputs / "recording").string() + " --out " + out.string();
  for (auto _ : state) {
    if (std::system(command.c_str()) != 0) {
      state.SkipWithError(("failed: " + command).c_str());
      break;
    }
  }
  state.counters["methods"] = 5;
  state.counters["frames"] = 300;
}
BENCHMARK(BM_FullReport5Methods300Frames)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace lidarloc

BENCHMARK_MAIN();
