// lidarloc info PATH: what a recording (or trajectory file) holds.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

double pathLength(const std::vector<Pose>& poses) {
  double length = 0;
  for (std::size_t i = 1; i < poses.size(); ++i) length += (poses[i].translation() - poses[i - 1].translation()).norm();
  return length;
}

std::vector<Pose> trajectoryPoses(const fs::path& file) {
  if (detectTrajectoryFormat(file) == TrajectoryFormat::Kitti) return readKittiPoses(file);
  std::vector<Pose> poses;
  for (const StampedPose& s : readTumPoses(file)) poses.push_back(s.pose);
  return poses;
}

void describeTrajectory(const fs::path& file) {
  const TrajectoryFormat format = detectTrajectoryFormat(file);
  const std::vector<Pose> poses = trajectoryPoses(file);
  std::printf("%s: %s trajectory, %zu poses, path length %.2f m\n", file.string().c_str(),
              format == TrajectoryFormat::Kitti ? "KITTI 3x4" : "TUM", poses.size(), pathLength(poses));
}

// How the scans are described: not at all, by their headers, or by reading every point.
enum class ScanDetail { None, Headers, Points };

void describeScans(const Recording& rec, ScanDetail detail) {
  std::vector<std::size_t> counts;
  std::size_t dropped = 0;
  bool with_time = false;
  Progress progress(detail == ScanDetail::Points ? "reading scans" : "reading scan headers", rec.size());
  for (std::size_t i = 0; i < rec.size(); ++i) {
    throwIfInterrupted();
    if (detail == ScanDetail::Points) {
      const Frame frame = rec.load(i);
      counts.push_back(frame.cloud.size());
      dropped += frame.dropped_nonfinite;
      with_time = with_time || frame.cloud.hasTime();
    } else {
      const ScanHeader header = rec.scanHeader(i);
      counts.push_back(header.points);
      with_time = with_time || header.has_time;
    }
    progress.advance();
  }
  progress.finish();
  std::sort(counts.begin(), counts.end());
  std::printf("points/scan:  min %zu, median %zu, max %zu%s\n", counts.front(), counts[counts.size() / 2],
              counts.back(),
              detail == ScanDetail::Points ? " (finite points)" : " (from the headers; --points reads every point)");
  std::printf("point times:  %s\n", with_time ? "per-point times present (deskewing possible)" : "none");
  if (dropped) std::printf("warning:      %zu NaN/Inf points dropped\n", dropped);
}

// A map folder from its map.json and the PCD header; with --points, read whole (time
// and memory).
void describeMap(const fs::path& dir, bool load) {
  const nlohmann::json info = readPriorMapInfo(dir);
  const ScanHeader header = readScanHeader(dir / "map.pcd");
  std::printf("map:          %s\n", dir.string().c_str());
  std::printf("frame:        %s\n", info["frame"].get<std::string>().c_str());
  std::printf("resolution:   %.3f m\n", info["resolution_m"].get<double>());
  std::printf("points:       %llu (map.pcd: %zu, %.1f MB)\n",
              static_cast<unsigned long long>(info["points"].get<std::uint64_t>()), header.points,
              static_cast<double>(fs::file_size(dir / "map.pcd")) / 1e6);
  const nlohmann::json& bounds = info["bounds"];
  if (bounds.is_object() && bounds.contains("min") && bounds.contains("max"))
    std::printf("bounds:       %s .. %s m\n", jsonForMessage(bounds["min"]).c_str(),
                jsonForMessage(bounds["max"]).c_str());
  std::printf("source:       %s\n", jsonForMessage(info.value("source", nlohmann::json::object())).c_str());
  if (!load) return;
  const auto start = std::chrono::steady_clock::now();
  const PriorMap map = readPriorMap(dir);
  const double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "loading:      read in %.2f s, %.0f MB in memory (localize loads the part around the vehicle into "
      "its search structures)\n",
      read_s, static_cast<double>(map.cloud.size() * (sizeof(Eigen::Vector3f) + sizeof(float))) / 1e6);
}

void describeRecording(const Recording& rec, ScanDetail detail) {
  std::printf("recording:    %s\n", rec.root().string().c_str());
  std::printf("layout:       %s\n", layoutName(rec.layout()));
  std::printf("frames:       %zu", rec.size());
  if (rec.size() > 0)
    std::printf(" (ids %lld..%lld)", static_cast<long long>(rec.frames().front().id),
                static_cast<long long>(rec.frames().back().id));
  std::printf("\n");
  const double duration = rec.size() > 1 ? rec.frames().back().timestamp - rec.frames().front().timestamp : 0.0;
  std::printf("duration:     %.3f s\n", duration);
  if (rec.hasGroundTruth()) {
    std::vector<Pose> poses;
    for (const auto& f : rec.frames()) poses.push_back(*f.ground_truth);
    std::printf("ground truth: %zu sensor poses, path length %.2f m\n", poses.size(), pathLength(poses));
  } else {
    std::printf("ground truth: none\n");
  }
  const bool has_scans = rec.size() > 0 && !rec.frames().front().scan_path.empty();
  if (has_scans && detail != ScanDetail::None) {
    describeScans(rec, detail);
  } else if (!has_scans) {
    std::printf("scans:        none (poses only)\n");
  }
  std::printf("conventions:\n");
  for (const std::string& c : rec.conventions()) std::printf("  - %s\n", c.c_str());
}

}  // namespace

void registerInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("info", "Describe a recording (any layout), a map folder or a trajectory file");
  static std::string path;
  static bool no_scans = false, points = false;
  static RecordingOptions bag_topics;
  cmd->add_option("PATH", path, "Recording folder or ROS bag, map folder (from `map`), or a KITTI/TUM trajectory file")
      ->required();
  addBagTopicOptions(cmd, bag_topics);
  cmd->add_flag("--no-scans", no_scans, "Do not read the scans (skip the points-per-scan statistics)");
  cmd->add_flag(
         "--points", points,
         "Read every point of every scan (finite points per scan, NaN/Inf counted) instead of the headers only; of a "
         "map: load it as `localize` does (time, memory)")
      ->excludes("--no-scans");
  cmd->callback([] {
    const fs::path p(path);
    if (fs::is_regular_file(p) && !isBagPath(p)) return describeTrajectory(p);
    if (isPriorMapFolder(p)) return describeMap(p, points);
    try {
      describeRecording(Recording::open(p, bag_topics), no_scans ? ScanDetail::None
                                                        : points ? ScanDetail::Points
                                                                 : ScanDetail::Headers);
    } catch (const InputError& e) {
      // A folder of trajectory files (such as KITTI ground truth) is described file by file.
      std::vector<fs::path> trajectories;
      if (fs::is_directory(p))
        for (const auto& entry : fs::directory_iterator(p))
          if (entry.path().extension() == ".txt" && entry.path().filename() != "times.txt")
            trajectories.push_back(entry.path());
      if (trajectories.empty() || e.file() != p) throw;
      std::sort(trajectories.begin(), trajectories.end());
      std::printf("%s: no scans; trajectory files:\n", p.string().c_str());
      for (const fs::path& t : trajectories) describeTrajectory(t);
    }
  });
}

}  // namespace lidarloc::app
