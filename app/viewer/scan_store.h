#pragma once
// Scans read on demand: a small cache for the frame on screen, and a map accumulated
// in the background from a subset of the frames, voxel-downsampled, so that long
// recordings open at once and stay responsive.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <future>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/geometry/voxel_key.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/odometry/voxel_index.h"

namespace lidarloc::viewer {

// The most recently used scans of a recording, read lazily (sensor frame).
class ScanCache {
 public:
  ScanCache(const Recording& recording, std::size_t capacity);
  // Throws InputError naming the file when the scan cannot be read.
  std::shared_ptr<const PointCloud> get(std::size_t index);
  // Starts reading index in the background unless it is cached or a read is running
  // (playback asks for the next frame while the current one is on screen).
  void prefetch(std::size_t index);
  ~ScanCache();

 private:
  std::shared_ptr<const PointCloud> cached(std::size_t index);

  const Recording& recording_;
  std::size_t capacity_;
  std::mutex mutex_;
  std::list<std::pair<std::size_t, std::shared_ptr<const PointCloud>>> entries_;  // most recent first
  std::future<void> prefetching_;
};

struct MapOptions {
  double voxel_size = 0.4;           // [m], one point kept per voxel
  std::size_t max_frames = 400;      // frames used, evenly spread over the recording
  std::size_t max_points = 3000000;  // voxels beyond this are dropped (the map says so)
};

struct MapCloud {
  std::vector<Eigen::Vector3f> points;  // world frame
  std::vector<float> intensity;
};

// Keeps the first point of every voxel of a grid, across calls.
class VoxelDownsampler {
 public:
  explicit VoxelDownsampler(double voxel_size, std::size_t expected_voxels = 0);
  // Adds the points of cloud placed by pose; returns how many were new voxels.
  std::size_t add(const PointCloud& cloud, const Pose& pose, MapCloud& out, std::size_t max_points);
  // Whether p is the first point in its voxel (which it then occupies).
  bool claim(const Eigen::Vector3f& p) {
    return occupied_.findOrInsert(keyOf(p, inverse_size_), 0) == odometry::VoxelIndex::kAbsent;
  }

 private:
  float inverse_size_;
  odometry::VoxelIndex occupied_;  // the voxels that hold a point (values unused)
};

// The first point of every voxel of cloud, with its intensity (and time): all that a
// view whose pixels are voxel-sized can show of it.
PointCloud thinned(const PointCloud& cloud, double voxel_size);
MapCloud thinned(const MapCloud& cloud, double voxel_size);

// What of a prior map the viewer shows: the part within this distance of the path [m].
inline constexpr double kPriorMapViewRadius = 80.0;

// Accumulates the map on its own thread; the UI polls snapshot().
class MapBuilder {
 public:
  // The scans of recording placed by poses (one per frame).
  MapBuilder(const Recording& recording, std::vector<Pose> poses, MapOptions options);
  // A prior map folder (`lidarloc map`), the part within kPriorMapViewRadius of the
  // positions of path (all of it for an empty path), on the same voxel grid and point
  // cap; one "frame" to build.
  MapBuilder(std::filesystem::path prior_map, const std::vector<Pose>& path, MapOptions options);
  ~MapBuilder();
  MapBuilder(const MapBuilder&) = delete;
  MapBuilder& operator=(const MapBuilder&) = delete;

  std::size_t framesDone() const { return frames_done_; }
  std::size_t framesTotal() const { return frame_indices_.size(); }
  bool finished() const { return finished_; }
  bool capped() const { return capped_; }
  // Wall time from start to completion (so far, while running).
  double buildSeconds() const;
  // Empty unless a scan failed to read (the map stops there).
  std::string error() const;
  // The map so far; version grows with every published update.
  std::shared_ptr<const MapCloud> snapshot(std::uint64_t* version) const;
  // Blocks until the map is complete (scripted screenshots).
  void wait();

 private:
  void build();  // the builder thread
  void accumulateScans(VoxelDownsampler& grid, MapCloud& map, const std::function<void()>& publish);
  void loadPriorMap(VoxelDownsampler& grid, MapCloud& map);

  const Recording* recording_ = nullptr;
  std::vector<Pose> poses_;
  std::filesystem::path prior_map_;
  MapOptions options_;
  std::vector<std::size_t> frame_indices_;
  std::atomic<std::size_t> frames_done_{0};
  std::atomic<bool> finished_{false};
  std::atomic<bool> capped_{false};
  std::atomic<bool> stop_{false};
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::atomic<double> build_seconds_{0};
  mutable std::mutex mutex_;
  std::shared_ptr<const MapCloud> published_;
  std::uint64_t version_ = 0;
  std::string error_;
  std::thread thread_;
};

}  // namespace lidarloc::viewer
