#pragma once
// Each subcommand lives in its own cmd_<name>.cpp and registers itself here.
// A command's callback throws lidarloc::Error (or InputError) on failure; main()
// prints it and exits non-zero.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "pipeline/recording/recording.h"

namespace lidarloc::app {

// The --force flag of every command that writes --out (see pipeline/common/atomic_output.h).
inline constexpr const char* kForceHelp =
    "Replace an existing --out that lidarloc did not write (never '/', the home or working folder, an input of the "
    "command, or a folder holding one)";

// --lidar-topic and --gt-topic of every command that reads a recording: which topics of
// a ROS bag hold the scans and the ground truth.
inline void addBagTopicOptions(CLI::App* command, RecordingOptions& options) {
  command->add_option("--lidar-topic", options.lidar_topic,
                      "ROS bag: the sensor_msgs/PointCloud2 topic of the scans (default: the only one, else "
                      "/carla/ego_vehicle/lidar)");
  command->add_option("--gt-topic", options.gt_topic,
                      "ROS bag: the nav_msgs/Odometry or geometry_msgs/PoseStamped topic of the ground truth (default: "
                      "/carla/ego_vehicle/odometry, else the only one)");
  command->add_option("--gt-frames", options.gt_frames,
                      "ROS bag: take the ground truth from /tf instead, the pose of CHILD in PARENT (PARENT,CHILD)");
}

// demo, render, report and map-eval need the rendering layer: they are registered for real in
// lidarloc-full and, in the lean `lidarloc`, as names that hand their command line to
// it (registerCommandOfFullCli). Both show these descriptions.
inline constexpr const char* kDemoDescription =
    "The main job: simulate the default town, register with the main methods, evaluate, write the report";
inline constexpr const char* kRenderDescription =
    "Render figures to PNG without a display: path, x/y/z, roll/pitch/yaw, quaternion, per-axis error, path "
    "coloured by ATE, drift, method comparison, scan alignment and maps. With --gt alone: the reference figures of "
    "a recording";
inline constexpr const char* kReportDescription =
    "Write report/index.html (self-contained: metrics table, every figure, run parameters, versions) and its "
    "Markdown twin report/report.md, with figures/ and metrics/ beside them";

inline constexpr const char* kMapEvalDescription =
    "How accurate and complete a map is: each point's distance to the simulated town's true surfaces (or to a "
    "reference map), the share of the surfaces seen from the route that it covers, moving objects counted apart; "
    "metrics.json, metrics.md and figures";

struct FigureCommands {
  void (*demo)(CLI::App&);
  void (*render)(CLI::App&);
  void (*report)(CLI::App&);
  void (*map_eval)(CLI::App&);
};

// main() of both executables: every command (the figure commands as given), signals,
// errors and exit codes. A NotInThisExecutable runs the same command line in
// lidarloc-full.
int runCommandLine(int argc, char** argv, const FigureCommands& figures);

// Replaces this process with the executable `name` installed beside this one
// (lidarloc-view, lidarloc-full). args[0] is what it sees as argv[0] (empty: its path).
// Throws Error if it cannot.
[[noreturn]] void execSibling(const std::string& name, const std::vector<std::string>& args);

void registerDemoCommand(CLI::App& app);
void registerInfoCommand(CLI::App& app);
void registerEvalCommand(CLI::App& app);
void registerSimulateCommand(CLI::App& app);
void registerRunCommand(CLI::App& app);
void registerMapCommand(CLI::App& app);
void registerLocalizeCommand(CLI::App& app);
void registerSlamCommand(CLI::App& app);
void registerBenchCommand(CLI::App& app);
void registerSweepCommand(CLI::App& app);
void registerRenderCommand(CLI::App& app);
void registerReportCommand(CLI::App& app);
void registerMapEvalCommand(CLI::App& app);
void registerViewCommand(CLI::App& app);
// A command of lidarloc-full, in the lean `lidarloc`: it takes any arguments (--help
// included) and throws NotInThisExecutable.
void registerCommandOfFullCli(CLI::App& app, const char* name, const char* description);

}  // namespace lidarloc::app
