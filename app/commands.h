#pragma once
// Each subcommand lives in its own cmd_<name>.cpp and registers itself here.
// A command's callback throws lidarloc::Error (or InputError) on failure; main()
// prints it and exits non-zero.
#include <CLI/CLI.hpp>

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

void registerDemoCommand(CLI::App& app);
void registerInfoCommand(CLI::App& app);
void registerEvalCommand(CLI::App& app);
void registerSimulateCommand(CLI::App& app);
void registerRunCommand(CLI::App& app);
void registerMapCommand(CLI::App& app);
void registerLocalizeCommand(CLI::App& app);
void registerBenchCommand(CLI::App& app);
void registerRenderCommand(CLI::App& app);
void registerReportCommand(CLI::App& app);
void registerViewCommand(CLI::App& app);

}  // namespace lidarloc::app
