#pragma once
// A small world, a recording of it and `lidarloc run`-style result folders, written in
// the shared formats, for the figure/report tests and benchmarks (no simulator needed).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc::test {

// A drive along gentle S-curves over a hill: frames at 10 Hz, ~9 m/s.
inline std::vector<Pose> syntheticDrive(std::size_t frames) {
  std::vector<Pose> poses;
  Eigen::Vector3d position(5, -3, 0);
  double yaw = 0.3;
  for (std::size_t i = 0; i < frames; ++i) {
    yaw += 0.025 * std::sin(0.04 * i);
    const double pitch = 0.05 * std::cos(0.03 * i), roll = 0.02 * std::sin(0.05 * i);
    position +=
        0.9 * Eigen::Vector3d(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
    poses.push_back(makePose(position, RollPitchYaw{roll, pitch, yaw}));
  }
  return poses;
}

// Round pillars (1.2 m radius, 8 m tall) scattered over the region the drive covers,
// plus a ground grid: the world as points.
inline std::vector<Eigen::Vector3d> pillarWorld(const std::vector<Pose>& drive, int pillars_per_100m = 12) {
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const Pose& p : drive) lo = lo.cwiseMin(p.translation().head<2>()), hi = hi.cwiseMax(p.translation().head<2>());
  lo -= Eigen::Vector2d(30, 30);
  hi += Eigen::Vector2d(30, 30);
  std::vector<Eigen::Vector3d> world;
  const int count = static_cast<int>(pillars_per_100m * ((hi - lo).sum() / 100.0));
  for (int i = 0; i < count; ++i) {
    // A fixed low-discrepancy scatter: the same world every run.
    const double u = std::fmod(0.618034 * (i + 1), 1.0), v = std::fmod(0.754878 * (i + 1), 1.0);
    const Eigen::Vector2d base = lo + Eigen::Vector2d(u * (hi.x() - lo.x()), v * (hi.y() - lo.y()));
    for (int a = 0; a < 24; ++a)
      for (double z = -1.6; z <= 6.5; z += 0.3)
        world.emplace_back(base.x() + 1.2 * std::cos(a * M_PI / 12), base.y() + 1.2 * std::sin(a * M_PI / 12), z);
  }
  for (double x = lo.x(); x <= hi.x(); x += 1.5)
    for (double y = lo.y(); y <= hi.y(); y += 1.5) world.emplace_back(x, y, -1.8);
  return world;
}

// What a sensor at pose sees of the world within range, in its own frame.
inline PointCloud scanOf(const std::vector<Eigen::Vector3d>& world, const Pose& pose, double range = 40) {
  PointCloud scan;
  const Pose to_sensor = pose.inverse();
  for (const auto& w : world) {
    if ((w - pose.translation()).squaredNorm() > range * range) continue;
    scan.points.push_back((to_sensor * w).cast<float>());
    scan.intensity.push_back(static_cast<float>(0.2 + 0.6 * std::fmod(std::abs(w.z()), 1.0)));
  }
  return scan;
}

// A folder-of-scans recording: scans/NNNNNN.ply (binary), poses.txt (KITTI), times.txt.
inline void writeRecording(const std::filesystem::path& dir, const std::vector<Pose>& poses,
                           const std::vector<Eigen::Vector3d>& world, double t0 = 1000.0) {
  std::filesystem::create_directories(dir / "scans");
  std::ofstream times(dir / "times.txt");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.ply", i);
    writePly(dir / "scans" / name, scanOf(world, poses[i]), PlyFormat::BinaryLittleEndian);
    char line[64];
    std::snprintf(line, sizeof line, "%.6f\n", t0 + 0.1 * i);
    times << line;
  }
  writeKittiPoses(dir / "poses.txt", poses);
}

// The reference with a growing error, as a method's estimate: a yaw drift about the
// start and a forward scale error.
inline std::vector<Pose> driftedCopy(const std::vector<Pose>& reference, double yaw_per_frame, double scale) {
  std::vector<Pose> out;
  const Pose start = reference.front();
  for (std::size_t i = 0; i < reference.size(); ++i) {
    Pose relative = start.inverse() * reference[i];
    relative.translation() *= scale;
    out.push_back(start * Pose(Eigen::AngleAxisd(yaw_per_frame * i, Eigen::Vector3d::UnitZ())) * relative);
  }
  return out;
}

// RESULTS/<method>/ as `lidarloc run` writes it (pipeline/results/frames_csv.h).
inline void writeRunFolder(const std::filesystem::path& results, const std::string& method,
                           const std::vector<Pose>& poses, double t0, double time_ms) {
  const std::filesystem::path dir = results / method;
  std::filesystem::create_directories(dir / "pairs");
  writeKittiPoses(dir / "poses_kitti.txt", poses);
  std::vector<StampedPose> stamped;
  std::ofstream frames(dir / "frames.csv");
  frames << "frame_index,frame_id,timestamp,fitness,inlier_ratio,iterations,converged,points_in,points_used,time_ms,"
            "flagged,reason\n";
  for (std::size_t i = 0; i < poses.size(); ++i) {
    stamped.push_back({t0 + 0.1 * i, poses[i]});
    char row[256];
    std::snprintf(row, sizeof row, "%zu,%zu,%.6f,0.01,0.9,12,1,20000,8000,%.3f,0,\n", i, i, t0 + 0.1 * i, time_ms);
    frames << row;
  }
  writeTumPoses(dir / "poses_tum.txt", stamped);
  std::ofstream run(dir / "run.json");
  char json[512];
  std::snprintf(json, sizeof json,
                "{\"method\": \"%s\", \"parameters\": {\"max_correspondence_distance\": 1.0, \"max_iterations\": 30}, "
                "\"recording\": {\"path\": \"synthetic\", \"layout\": \"scan-folder\", \"frames\": %zu}, "
                "\"lidarloc_version\": \"test\", \"totals\": {\"frames\": %zu, \"median_ms\": %.3f, \"mean_ms\": %.3f, "
                "\"hz\": %.3f, \"failures\": 0}}\n",
                method.c_str(), poses.size(), poses.size(), time_ms, time_ms, 1000.0 / time_ms);
  run << json;
}

}  // namespace lidarloc::test
