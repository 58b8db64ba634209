// lidarloc run RECORDING --method NAME[,NAME...|all] --out RESULTS: registers a
// recording with one or more methods in one pass and writes RESULTS/<method>/.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registry.h"
#include "pipeline/registration/runner.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct RunOptions {
  std::string recording;
  RecordingOptions bag_topics;
  std::string methods;
  std::string out;
  std::vector<std::string> configs;
  std::vector<std::string> assignments;
  std::size_t max_frames = 0;
  std::size_t every = 1;
  bool force = false;
};

void printSummary(const std::vector<MethodRun>& runs, const fs::path& out) {
  std::printf("%-18s %7s %8s %10s %10s %8s  %s\n", "method", "frames", "flagged", "median ms", "mean ms", "Hz",
              "results");
  for (const MethodRun& run : runs) {
    const RunTotals t = run.totals();
    std::printf("%-18s %7zu %8zu %10.2f %10.2f %8.2f  %s\n", run.method.c_str(), t.frames, t.failures, t.median_ms,
                t.mean_ms, t.hz, (out / run.method).string().c_str());
  }
}

void run(const RunOptions& o) {
  ParameterOverrides overrides;
  for (const std::string& file : o.configs) overrides.addFile(file);
  for (const std::string& assignment : o.assignments) overrides.addAssignment(assignment);
  const std::vector<std::string> methods = parseMethodList(o.methods);
  RegistrationSetup setup = setUpRegistration(methods, overrides);
  const Recording recording = Recording::open(o.recording, o.bag_topics);
  // The result folders exist (as staging folders) before hours of work, so that an
  // unwritable RESULTS fails now.
  OutputPolicy policy{"run", {o.recording}, o.force};
  policy.inputs.insert(policy.inputs.end(), o.configs.begin(), o.configs.end());
  ResultFolders folders(o.out, methods, policy);
  const std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, {setup.limits, o.max_frames, o.every});
  folders.writeAndCommit(recording, runs, setup.limits);
  printSummary(runs, o.out);
}

}  // namespace

void registerRunCommand(CLI::App& app) {
  static RunOptions options;
  std::string method_names;
  for (const std::string& m : registrationMethods()) method_names += (method_names.empty() ? "" : ", ") + m;
  auto* cmd = app.add_subcommand(
      "run", "Register a recording with one or more methods; write trajectories, thesis pair files and reports");
  cmd->add_option("RECORDING", options.recording,
                  "Recording: a folder (CARLA, KITTI odometry or a folder of scans) or a ROS bag (ROS1 .bag, ROS2 "
                  "folder, .db3 or .mcap)")
      ->required();
  addBagTopicOptions(cmd, options.bag_topics);
  cmd->add_option("-m,--method", options.methods, "Methods, comma-separated, or 'all': " + method_names)->required();
  cmd->add_option("-o,--out", options.out,
                  "Results folder: each method writes RESULTS/<method>/, replacing only a folder lidarloc wrote")
      ->required();
  cmd->add_flag("--force", options.force, kForceHelp);
  cmd->add_option("-c,--config", options.configs,
                  "Parameter file, JSON or YAML: {method: {name: value}, plausibility: {...}} (may repeat)");
  cmd->add_option("--set", options.assignments,
                  "One parameter, METHOD.NAME=VALUE or plausibility.NAME=VALUE (may repeat; after --config)");
  cmd->add_option("--max-frames", options.max_frames, "Register only N frames (0: all)")
      ->check(CLI::Range(std::size_t{0}, std::size_t{1000000000}));
  cmd->add_option("--every", options.every,
                  "Register every N-th frame (0, N, 2N, ...): sparse keyframes from any recording")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}));
  cmd->footer("Defaults and their documentation: assets/config/registration.json.");
  cmd->callback([] { run(options); });
}

}  // namespace lidarloc::app
