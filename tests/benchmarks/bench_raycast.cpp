// Ray-casting throughput of the built-in simulator.
//   bench_raycast --benchmark_filter=Sweep    rays/s of whole LIDAR sweeps, per preset
//   bench_raycast --benchmark_filter=Packet   Embree packet widths on the same rays
//   bench_raycast --benchmark_filter=Record   a binary-PLY hdl64 recording, s per 300 frames
#include <benchmark/benchmark.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "pipeline/simulation/raycaster.h"
#include "pipeline/simulation/simulation.h"

using namespace lidarloc;
using namespace lidarloc::sim;
namespace fs = std::filesystem;

namespace {

std::shared_ptr<const Town> downtown() {
  static const auto town = std::make_shared<const Town>(loadTown("downtown"));
  return town;
}

const std::vector<std::string>& presets() { return lidarPresetNames(); }

// Whole sweeps as `lidarloc simulate` casts them: poses per column, traffic, noise
// and dropoff included. Frames advance so that the ego drives through the town.
void BM_Sweep(benchmark::State& state) {
  SimulationConfig config;
  config.lidar = lidarPreset(presets()[state.range(0)]);
  config.frames = 400;
  const Simulation sim(downtown(), config);
  std::size_t frame = 100, rays = 0, points = 0, sweeps = 0;
  for (auto _ : state) {
    const PointCloud cloud = sim.scan(frame);
    benchmark::DoNotOptimize(cloud.points.data());
    state.PauseTiming();
    rays += sim.raysCast(frame);
    points += cloud.size();
    ++sweeps;
    frame = 100 + (frame + 7 - 100) % 300;
    state.ResumeTiming();
  }
  state.SetLabel(config.lidar.preset);
  state.SetItemsProcessed(static_cast<std::int64_t>(rays));
  state.counters["rays/s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["points/sweep"] = static_cast<double>(points) / sweeps;
  state.counters["rays/sweep"] = static_cast<double>(config.lidar.raysPerFrame());
}
BENCHMARK(BM_Sweep)->DenseRange(0, 4)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same hdl64 sweep's rays (from a standing sensor) through Embree in packets of
// 1, 4, 8 and 16, on all cores.
void BM_Packet(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  SimulationConfig config;
  config.frames = 200;
  const Simulation sim(downtown(), config);
  const LidarConfig& lidar = config.lidar;
  const Pose sensor = sim.sensorPose(sim.frameTimestamp(150));
  const std::vector<double> elevations = lidar.channelElevations();
  const int channels = lidar.channels, columns = lidar.raysPerChannel();
  std::vector<Ray> rays;
  for (int c = 0; c < columns; ++c)
    for (int i = 0; i < channels; ++i) {
      const double az = 2 * M_PI * c / columns, el = elevations[i] * M_PI / 180;
      Ray r;
      r.origin = sensor.translation().cast<float>();
      r.direction =
          (sensor.linear() * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)))
              .cast<float>();
      r.max_distance = static_cast<float>(lidar.range);
      rays.push_back(r);
    }
  const RayCaster caster(downtown()->mesh());
  std::vector<Hit> hits(rays.size());
  for (auto _ : state) {
    tbb::parallel_for(tbb::blocked_range<int>(0, columns, 16), [&](const tbb::blocked_range<int>& b) {
      const std::size_t first = static_cast<std::size_t>(b.begin()) * channels;
      caster.intersect(rays.data() + first, hits.data() + first, static_cast<std::size_t>(b.size()) * channels, nullptr,
                       width);
    });
    benchmark::DoNotOptimize(hits.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rays.size()));
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * rays.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Packet)->Arg(1)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond)->UseRealTime();

// A binary-PLY hdl64 recording written by simulate() (town generation included), 60
// frames, reported as seconds per 300 frames.
void BM_Record(benchmark::State& state) {
  const fs::path out = fs::temp_directory_path() / ("lidarloc-bench-record-" + std::to_string(::getpid()));
  SimulationConfig config;
  config.frames = 60;
  config.format = PlyFormat::BinaryLittleEndian;
  for (auto _ : state) simulate(config, out, {"simulate"});
  fs::remove_all(out);
  // Rate inverted: elapsed seconds / (runs * 60 / 300) = seconds per 300 frames.
  state.counters["s/300frames"] = benchmark::Counter(60.0 / 300.0 * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Record)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
