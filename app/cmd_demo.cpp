// lidarloc demo: the main job end to end on the built-in town. Simulates a drive,
// registers it with the main methods, evaluates them and writes the HTML report.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/figure_output.h"
#include "pipeline/common/error.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/runner.h"
#include "pipeline/simulation/simulation.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct DemoOptions {
  std::string out = "lidarloc-demo";
  std::string town = "downtown";
  std::string lidar = "hdl64";
  std::size_t frames = 250;
  std::uint64_t seed = 3;  // a drive with a turn and a 7 m climb
  std::string methods = "lidarloc,pcl-gicp,pcl-ndt,pcl-icp-plane,thesis-voxel-icp";
  bool force = false;
};

void step(int number, const char* what) { std::fprintf(stderr, "demo [%d/4] %s\n", number, what); }

void runDemo(const DemoOptions& o) {
  const fs::path out(o.out);
  const fs::path recording_dir = out / "recording";
  const fs::path results_dir = out / "results";
  const std::vector<std::string> methods = parseMethodList(o.methods);
  RegistrationSetup setup = setUpRegistration(methods, ParameterOverrides());
  // Each part is checked before the first one takes minutes.
  const OutputPolicy policy{"demo", {}, o.force};
  OutputContainer folder(out, policy);
  checkOutputTarget(recording_dir, policy);
  checkOutputTarget(out / "report", policy);
  for (const std::string& method : methods) checkOutputTarget(results_dir / method, policy);

  step(1, "simulating the town drive");
  sim::SimulationConfig config;
  config.town = o.town;
  config.seed = o.seed;
  config.frames = o.frames;
  config.lidar = sim::lidarPreset(o.lidar);
  config.format = PlyFormat::BinaryLittleEndian;  // ASCII sweeps of 120k points are 6 MB each
  const sim::SimulationSummary summary = sim::simulate(config, recording_dir, policy);
  std::fprintf(stderr, "demo: %zu frames, %.0f m driven, %.1f s\n", summary.frames, summary.driven_length,
               summary.wall_seconds);

  step(2, ("registering with " + o.methods).c_str());
  const Recording recording = Recording::open(recording_dir);
  ResultFolders folders(results_dir, methods, {"demo", {recording_dir}, o.force});
  const std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, {setup.limits, 0});
  folders.writeAndCommit(recording, runs, setup.limits);

  step(3, "evaluating and rendering the figures");
  FigureCommandOptions report;
  report.results = {results_dir.string()};
  report.ground_truth = recording_dir.string();
  report.out = (out / "report").string();
  report.force = o.force;
  const fs::path index = writeReport(report);

  folder.keep();
  step(4, "done");
  std::printf("%-18s %10s %8s %8s\n", "method", "median ms", "Hz", "flagged");
  for (const MethodRun& run : runs) {
    const RunTotals t = run.totals();
    std::printf("%-18s %10.2f %8.2f %8zu\n", run.method.c_str(), t.median_ms, t.hz, t.failures);
  }
  std::printf("recording: %s\nresults:   %s\nreport:    %s\n", recording_dir.string().c_str(),
              results_dir.string().c_str(), index.string().c_str());
}

}  // namespace

void registerDemoCommand(CLI::App& app) {
  static DemoOptions options;
  auto* cmd = app.add_subcommand("demo", kDemoDescription);
  cmd->add_option("-o,--out", options.out, "Output folder (recording/, results/, report/)")->capture_default_str();
  cmd->add_flag("--force", options.force, kForceHelp);
  cmd->add_option("--town", options.town, "Town in assets/towns/")->capture_default_str();
  cmd->add_option("--lidar", options.lidar, "LIDAR preset")->capture_default_str();
  cmd->add_option("--frames", options.frames, "Frames to simulate (10 Hz)")
      ->check(CLI::Range(10, 100000))
      ->capture_default_str();
  cmd->add_option("--seed", options.seed, "Seed of route, traffic and sensor noise")->capture_default_str();
  cmd->add_option("-m,--method", options.methods, "Methods, comma-separated, or 'all'")->capture_default_str();
  cmd->callback([] { runDemo(options); });
}

}  // namespace lidarloc::app
