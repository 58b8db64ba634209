// lidarloc localize RECORDING --map MAP --out RESULTS: tracks the vehicle in a prior
// map (from `lidarloc map`) and writes RESULTS/localize/ in the run-folder format, so
// that eval, render, report and view read it as they read `lidarloc run`.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/error.h"
#include "pipeline/localization/localizer.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/runner.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct LocalizeCommandOptions {
  std::string recording, map, out, init = "gt";
  RecordingOptions bag_topics;
  std::vector<std::string> configs, assignments;
  std::size_t max_frames = 0;
  bool force = false;
};

void run(const LocalizeCommandOptions& o) {
  ParameterOverrides overrides;
  for (const std::string& file : o.configs) overrides.addFile(file);
  for (const std::string& assignment : o.assignments) overrides.addAssignment(assignment);
  // Checks every section, as `run` does, and gives the odometry's plausibility limits.
  const RegistrationSetup setup = setUpRegistration({}, overrides);
  const ParameterDefaults& defaults = ParameterDefaults::builtin();
  LocalizeOptions options;
  try {
    options.start = parseLocalizationStart(o.init);
  } catch (const Error& e) {
    throw Error("--init " + o.init + ": " + e.what());
  }
  options.params =
      LocalizationParams::fromParameters(defaults.merged(kLocalizeSection, overrides.section(kLocalizeSection)));
  options.odometry_params = defaults.merged("lidarloc", overrides.section("lidarloc"));
  options.odometry_limits = setup.limits;
  options.max_frames = o.max_frames;

  const Recording recording = Recording::open(o.recording, o.bag_topics);
  OutputPolicy policy{"localize", {o.recording, o.map}, o.force};
  policy.inputs.insert(policy.inputs.end(), o.configs.begin(), o.configs.end());
  ResultFolders folders(o.out, {"localize"}, policy);

  const auto load_start = std::chrono::steady_clock::now();
  const PriorMap map = readPriorMap(o.map);
  const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count();
  MethodRun run = localizeRecording(recording, map, options);
  // Figures and the viewer show the localized path in this map.
  run.parameters["map"] = priorMapRunEntry(o.map, map);
  folders.writeAndCommit(recording, {run}, setup.limits);

  const RunTotals t = run.totals();
  std::size_t bridged = 0, lost = 0;
  for (const FrameRecord& f : run.frames) {
    bridged += f.reason == "bridged" ? 1 : 0;
    lost += f.reason == "lost" ? 1 : 0;
  }
  std::printf("map:       %s, %zu points, read in %.2f s; search structures %.0f MB\n", o.map.c_str(), map.cloud.size(),
              load_seconds, run.parameters["map_memory_bytes"].get<double>() / 1e6);
  std::printf("localized: %zu frames, %zu bridged by odometry, %zu lost; median %.2f ms, %.1f Hz\n", t.frames, bridged,
              lost, t.median_ms, t.hz);
  std::printf("results:   %s\n", (fs::path(o.out) / "localize").string().c_str());
}

}  // namespace

void registerLocalizeCommand(CLI::App& app) {
  static LocalizeCommandOptions o;
  auto* cmd = app.add_subcommand("localize",
                                 "Localize a recording in a prior map (from `map`): tracking from a "
                                 "known or guessed start, bridged by odometry where the map does not match");
  cmd->add_option("RECORDING", o.recording, "Recording (any layout `run` reads, a ROS bag too)")->required();
  addBagTopicOptions(cmd, o.bag_topics);
  cmd->add_option("--map", o.map, "Map folder written by `lidarloc map`")->required();
  cmd->add_option("-o,--out", o.out, "Results folder: writes RESULTS/localize/, replacing only a folder lidarloc wrote")
      ->required();
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->add_option("--init", o.init,
                  "Start: 'gt' (the first ground-truth pose), a guess X,Y,Z,YAW_DEG of the sensor in the map frame "
                  "(metres and degrees off), refined by a search around it, or 'global' (no prior: a place search over "
                  "the whole map, verified by registration)")
      ->capture_default_str();
  cmd->add_option("-c,--config", o.configs,
                  "Parameter file, JSON or YAML: {localize: {...}, lidarloc: {...}, plausibility: {...}} (may repeat)");
  cmd->add_option("--set", o.assignments, "One parameter, SECTION.NAME=VALUE (may repeat; after --config)");
  cmd->add_option("--max-frames", o.max_frames, "Localize only the first N frames (0: all)")
      ->check(CLI::Range(std::size_t{0}, std::size_t{1000000000}));
  cmd->footer(
      "Defaults and their documentation: the 'localize' section of assets/config/registration.json. "
      "Evaluate with `lidarloc eval RESULTS --gt RECORDING --align none`.");
  cmd->callback([] { run(o); });
}

}  // namespace lidarloc::app
