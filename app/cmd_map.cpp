// lidarloc map RECORDING --out MAP | lidarloc map --town NAME --out MAP: a prior map
// for `lidarloc localize`, from a recording's scans at known poses or surveyed from a
// built-in town.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/error.h"
#include "pipeline/evaluation/trajectory.h"
#include "pipeline/localization/map_building.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/recording.h"
#include "pipeline/simulation/town.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct MapOptions {
  std::string recording, town, poses, out;
  RecordingOptions bag_topics;
  std::uint64_t town_seed = 0;
  double resolution = SurveyMapOptions{}.resolution;
  double max_height = SurveyMapOptions{}.max_height;
  double min_range = RecordingMapOptions{}.min_range;
  double max_range = RecordingMapOptions{}.max_range;
  bool keep_moving = false, force = false;
  CLI::Option* town_seed_opt = nullptr;
};

// A pose per recording frame from an estimate: by frame id where it has ids, else by
// timestamp, else line by line when the counts agree.
std::vector<std::optional<Pose>> posesFrom(const fs::path& source, const Recording& recording) {
  const evaluation::GroundTruth reference = evaluation::groundTruthOf(recording);
  const std::vector<evaluation::MethodEstimate> estimates = evaluation::loadEstimates(source, reference);
  if (estimates.size() != 1)
    throw InputError(source, "holds " + std::to_string(estimates.size()) +
                                 " trajectories; name one method folder (RESULTS/<method>) or file");
  const evaluation::Trajectory& t = estimates.front().trajectory;
  std::vector<std::optional<Pose>> poses(recording.size());
  std::size_t matched = 0;
  if (t.hasIds()) {
    std::map<std::int64_t, std::size_t> by_id;
    for (std::size_t i = 0; i < t.size(); ++i) by_id[t.ids[i]] = i;
    for (std::size_t i = 0; i < recording.size(); ++i)
      if (const auto it = by_id.find(recording.info(i).id); it != by_id.end())
        poses[i] = t.poses[it->second], ++matched;
  } else if (t.hasTimestamps()) {
    constexpr double kSameTime = 1e-3;  // s
    std::size_t k = 0;
    for (std::size_t i = 0; i < recording.size(); ++i) {
      const double stamp = recording.info(i).timestamp;
      while (k + 1 < t.size() && t.timestamps[k + 1] <= stamp + kSameTime) ++k;
      if (std::abs(t.timestamps[k] - stamp) <= kSameTime) poses[i] = t.poses[k], ++matched;
    }
  } else {
    if (t.size() != recording.size())
      throw InputError(source, "has " + std::to_string(t.size()) + " poses, no frame ids and no times, but " +
                                   recording.root().string() + " has " + std::to_string(recording.size()) + " frames");
    for (std::size_t i = 0; i < t.size(); ++i) poses[i] = t.poses[i];
    matched = t.size();
  }
  if (matched == 0) throw InputError(source, "no pose matches a frame of " + recording.root().string());
  return poses;
}

void printMap(const PriorMap& map, const fs::path& out) {
  const Eigen::AlignedBox3f box = map.bounds();
  const Eigen::Vector3f size = box.sizes();
  std::printf("wrote %s: %zu points at %.2f m, %.0f x %.0f x %.0f m, %.1f MB on disk\n", out.string().c_str(),
              map.cloud.size(), map.resolution, size.x(), size.y(), size.z(),
              static_cast<double>(fs::file_size(out / "map.pcd")) / 1e6);
}

void run(const MapOptions& o) {
  if (o.recording.empty() == o.town.empty()) throw Error("give either a RECORDING or --town NAME");
  if (!o.town.empty()) {
    if (!o.poses.empty()) throw Error("--poses places a recording's scans; a --town survey has none");
    OutputPolicy policy{"map", {}, o.force};
    if (fs::exists(o.town)) policy.inputs.push_back(o.town);
    checkOutputTarget(o.out, policy);
    const sim::Town town = sim::loadTown(o.town, o.town_seed_opt->count() ? std::optional(o.town_seed) : std::nullopt);
    const PriorMap map = surveyMap(town, {o.resolution, o.max_height});
    writePriorMap(map, o.out, policy);
    return printMap(map, o.out);
  }
  OutputPolicy policy{"map", {o.recording}, o.force};
  if (!o.poses.empty()) policy.inputs.push_back(o.poses);
  const Recording recording = Recording::open(o.recording, o.bag_topics);
  checkOutputTarget(o.out, policy);  // after open: its scans and pose files are inputs too
  std::vector<std::optional<Pose>> poses;
  if (o.poses.empty()) {
    if (!recording.hasGroundTruth())
      throw InputError(recording.root(), "has no ground-truth poses to place its scans; give --poses");
    for (const FrameInfo& f : recording.frames()) poses.push_back(f.ground_truth);
  } else {
    poses = posesFrom(o.poses, recording);
  }
  RecordingMapStats stats;
  const PriorMap map =
      mapFromRecording(recording, poses, {o.resolution, o.min_range, o.max_range, !o.keep_moving}, &stats);
  writePriorMap(map, o.out, policy);
  printMap(map, o.out);
  std::printf("%zu frames, %zu points accumulated; %zu of %zu voxels removed as moving objects\n", stats.frames,
              stats.points, stats.removed_voxels, stats.voxels);
}

}  // namespace

void registerMapCommand(CLI::App& app) {
  static MapOptions o;
  auto* cmd = app.add_subcommand(
      "map",
      "Build a prior map for `localize`: a recording's scans at their poses (moving objects removed), or a "
      "survey of a built-in town");
  cmd->add_option("RECORDING", o.recording, "Recording (folder or ROS bag) whose scans make the map");
  addBagTopicOptions(cmd, o.bag_topics);
  cmd->add_option("--town", o.town, "Survey a built-in town (name in assets/towns/ or a scene .json) instead");
  o.town_seed_opt = cmd->add_option("--town-seed", o.town_seed, "Override the town file's layout_seed (with --town)");
  cmd->add_option("--poses", o.poses,
                  "Place the scans at these poses instead of the ground truth: RESULTS/<method> of `run` or "
                  "`localize`, or a KITTI/TUM file");
  cmd->add_option("-o,--out", o.out, "Map folder to write (map.pcd, map.json)")->required();
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->add_option("--voxel", o.resolution, "Map resolution [m]: one point (a centroid) per voxel")
      ->check(CLI::Range(0.02, 10.0))
      ->capture_default_str();
  cmd->add_option("--max-height", o.max_height, "Survey: leave out surfaces higher above the road [m]")
      ->check(CLI::Range(0.5, 1000.0))
      ->capture_default_str();
  cmd->add_option("--min-range", o.min_range, "Recording: drop points closer to the sensor [m] (the vehicle)")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--max-range", o.max_range, "Recording: drop points farther from the sensor [m]")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_flag("--keep-moving", o.keep_moving, "Recording: keep what moved (no free-space check)");
  cmd->callback([] { run(o); });
}

}  // namespace lidarloc::app
