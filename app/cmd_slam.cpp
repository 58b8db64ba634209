// lidarloc slam RECORDING --out RESULTS: the lidarloc odometry with loop closure and a
// pose graph; writes RESULTS/slam/, a run folder like `run`'s, with loops.csv.
#include <cstdio>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/error.h"
#include "pipeline/localization/slam.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/runner.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct SlamCommandOptions {
  std::string recording, out;
  RecordingOptions bag_topics;
  std::vector<std::string> configs, assignments;
  std::size_t max_frames = 0;
  bool force = false;
};

void run(const SlamCommandOptions& o) {
  ParameterOverrides overrides;
  for (const std::string& file : o.configs) overrides.addFile(file);
  for (const std::string& assignment : o.assignments) overrides.addAssignment(assignment);
  RegistrationSetup setup = setUpRegistration({"lidarloc"}, overrides);
  setup.tasks.front().max_frames = o.max_frames;
  const LocalizationParams params = LocalizationParams::fromParameters(
      ParameterDefaults::builtin().merged(kLocalizeSection, overrides.section(kLocalizeSection)));

  const Recording recording = Recording::open(o.recording, o.bag_topics);
  OutputPolicy policy{"slam", {o.recording}, o.force};
  policy.inputs.insert(policy.inputs.end(), o.configs.begin(), o.configs.end());
  ResultFolders folders(o.out, {"slam"}, policy);

  PassOptions pass;
  pass.limits = setup.limits;
  pass.max_frames = o.max_frames;
  std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, pass);
  MethodRun slam = std::move(runs.front());
  const SlamOptions options;
  const SlamResult result = closeLoops(recording, slam, params, options);
  slam.method = "slam";
  slam.poses = result.poses;
  slam.parameters = {{"odometry", slam.parameters}, {"localize", params.toJson()}, {"slam", result.toJson(options)}};
  slam.extra_files.emplace_back("loops.csv", result.loopsCsv());
  folders.writeAndCommit(recording, {slam}, setup.limits);

  std::printf("slam:    %zu frames, %zu keyframes; %zu loop candidates, %zu accepted; search %.1f s, graph %.2f s\n",
              slam.poses.size(), result.keyframes.size(), result.loops.size(), result.accepted, result.search_seconds,
              result.optimize_seconds);
  std::printf("results: %s\n", (fs::path(o.out) / "slam").string().c_str());
}

}  // namespace

void registerSlamCommand(CLI::App& app) {
  static SlamCommandOptions o;
  auto* cmd = app.add_subcommand("slam",
                                 "The lidarloc odometry with loop closure: Scan Context candidates verified by "
                                 "registration, a pose graph solved with Ceres; writes RESULTS/slam/ and loops.csv");
  cmd->add_option("RECORDING", o.recording, "Recording (any layout `run` reads, a ROS bag too)")->required();
  addBagTopicOptions(cmd, o.bag_topics);
  cmd->add_option("-o,--out", o.out, "Results folder: writes RESULTS/slam/, replacing only a folder lidarloc wrote")
      ->required();
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->add_option("--config", o.configs,
                  "Parameter file, JSON or YAML: {lidarloc: {...}, localize: {...}, plausibility: {...}} (may repeat)");
  cmd->add_option("--set", o.assignments, "One parameter, SECTION.NAME=VALUE (may repeat; after the files)");
  cmd->add_option("--max-frames", o.max_frames, "Register at most this many frames (0: all)");
  cmd->callback([] { run(o); });
}

}  // namespace lidarloc::app
