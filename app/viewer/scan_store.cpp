#include "app/viewer/scan_store.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <type_traits>
#include <unordered_set>

#include "pipeline/common/error.h"
#include "pipeline/localization/prior_map.h"

namespace lidarloc::viewer {

ScanCache::ScanCache(const Recording& recording, std::size_t capacity)
    : recording_(recording), capacity_(std::max<std::size_t>(capacity, 1)) {}

ScanCache::~ScanCache() {
  if (prefetching_.valid()) prefetching_.wait();
}

std::shared_ptr<const PointCloud> ScanCache::cached(std::size_t index) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = entries_.begin(); it != entries_.end(); ++it)
    if (it->first == index) {
      entries_.splice(entries_.begin(), entries_, it);
      return it->second;
    }
  return nullptr;
}

void ScanCache::prefetch(std::size_t index) {
  if (index >= recording_.size()) return;
  if (prefetching_.valid() && prefetching_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  if (cached(index)) return;
  prefetching_ = std::async(std::launch::async, [this, index] {
    try {
      get(index);
    } catch (const Error&) {
      // Reported when the frame is shown: get() reads it again and throws there.
    }
  });
}

std::shared_ptr<const PointCloud> ScanCache::get(std::size_t index) {
  if (auto hit = cached(index)) return hit;
  auto cloud = std::make_shared<const PointCloud>(recording_.load(index).cloud);
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.emplace_front(index, cloud);
  if (entries_.size() > capacity_) entries_.pop_back();
  return cloud;
}

VoxelDownsampler::VoxelDownsampler(double voxel_size, std::size_t expected_voxels)
    : inverse_size_(static_cast<float>(1.0 / voxel_size)) {
  occupied_.clear(expected_voxels);
}

std::size_t VoxelDownsampler::add(const PointCloud& cloud, const Pose& pose, MapCloud& out, std::size_t max_points) {
  const Eigen::Matrix3f rotation = pose.rotation().cast<float>();
  const Eigen::Vector3f translation = pose.translation().cast<float>();
  std::size_t added = 0;
  for (std::size_t i = 0; i < cloud.size() && out.points.size() < max_points; ++i) {
    const Eigen::Vector3f p = rotation * cloud.points[i] + translation;
    if (!claim(p)) continue;
    out.points.push_back(p);
    out.intensity.push_back(cloud.intensity[i]);
    ++added;
  }
  return added;
}

namespace {

// PointCloud or MapCloud; a scan's per-point times are kept too.
template <class Cloud>
Cloud thinnedCloud(const Cloud& cloud, double voxel_size) {
  VoxelDownsampler grid(voxel_size, cloud.points.size() / 4);
  Cloud out;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    if (!grid.claim(cloud.points[i])) continue;
    out.points.push_back(cloud.points[i]);
    out.intensity.push_back(cloud.intensity[i]);
    if constexpr (std::is_same_v<Cloud, PointCloud>)
      if (cloud.hasTime()) out.time.push_back(cloud.time[i]);
  }
  return out;
}

}  // namespace

PointCloud thinned(const PointCloud& cloud, double voxel_size) { return thinnedCloud(cloud, voxel_size); }
MapCloud thinned(const MapCloud& cloud, double voxel_size) { return thinnedCloud(cloud, voxel_size); }

MapBuilder::MapBuilder(const Recording& recording, std::vector<Pose> poses, MapOptions options)
    : recording_(&recording), poses_(std::move(poses)), options_(options) {
  const std::size_t n = std::min(poses_.size(), recording.size());
  const std::size_t used = std::min(n, std::max<std::size_t>(options_.max_frames, 1));
  for (std::size_t k = 0; k < used; ++k) frame_indices_.push_back(used > 1 ? k * (n - 1) / (used - 1) : 0);
  published_ = std::make_shared<const MapCloud>();
  thread_ = std::thread([this] { build(); });
}

MapBuilder::MapBuilder(std::filesystem::path prior_map, const std::vector<Pose>& path, MapOptions options)
    : poses_(path), prior_map_(std::move(prior_map)), options_(options) {
  frame_indices_ = {0};
  published_ = std::make_shared<const MapCloud>();
  thread_ = std::thread([this] { build(); });
}

MapBuilder::~MapBuilder() {
  stop_ = true;
  thread_.join();
}

std::string MapBuilder::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

std::shared_ptr<const MapCloud> MapBuilder::snapshot(std::uint64_t* version) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (version) *version = version_;
  return published_;
}

double MapBuilder::buildSeconds() const {
  if (finished_) return build_seconds_;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
}

void MapBuilder::wait() {
  while (!finished_) std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

void MapBuilder::build() {
  // Below the UI thread's priority: the map may take a while, the window must not.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  VoxelDownsampler grid(options_.voxel_size);
  MapCloud map;
  auto publish = [&] {
    auto copy = std::make_shared<const MapCloud>(map);
    std::lock_guard<std::mutex> lock(mutex_);
    published_ = std::move(copy);
    ++version_;
  };
  try {
    if (prior_map_.empty())
      accumulateScans(grid, map, publish);
    else
      loadPriorMap(grid, map);
  } catch (const Error& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = e.what();
  }
  publish();
  build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  finished_ = true;
}

void MapBuilder::accumulateScans(VoxelDownsampler& grid, MapCloud& map, const std::function<void()>& publish) {
  auto last_publish = std::chrono::steady_clock::now();
  for (std::size_t index : frame_indices_) {
    if (stop_) break;
    const Frame frame = recording_->load(index);
    grid.add(frame.cloud, poses_[index], map, options_.max_points);
    if (map.points.size() >= options_.max_points) capped_ = true;
    ++frames_done_;
    // Each update is copied, recoloured and uploaded by the UI: every 1.5 s is enough
    // to watch the map grow.
    if (std::chrono::steady_clock::now() - last_publish > std::chrono::milliseconds(1500)) {
      publish();
      last_publish = std::chrono::steady_clock::now();
    }
    if (capped_) break;
  }
}

void MapBuilder::loadPriorMap(VoxelDownsampler& grid, MapCloud& map) {
  const PriorMap prior = readPriorMap(prior_map_);
  // Cells of the ground plane within the radius of a pose of the path.
  constexpr double kCell = 10.0;
  const int reach = static_cast<int>(std::ceil(kPriorMapViewRadius / kCell));
  auto key = [](std::int64_t i, std::int64_t j) {
    return static_cast<std::uint64_t>(i) << 32 ^ static_cast<std::uint32_t>(j);
  };
  std::unordered_set<std::uint64_t> near;
  for (const Pose& pose : poses_) {
    const auto ci = static_cast<std::int64_t>(std::floor(pose.translation().x() / kCell));
    const auto cj = static_cast<std::int64_t>(std::floor(pose.translation().y() / kCell));
    for (int di = -reach; di <= reach; ++di)
      for (int dj = -reach; dj <= reach; ++dj)
        if (di * di + dj * dj <= reach * reach) near.insert(key(ci + di, cj + dj));
  }
  PointCloud kept;
  for (std::size_t i = 0; i < prior.cloud.size(); ++i) {
    const Eigen::Vector3f& p = prior.cloud.points[i];
    if (!poses_.empty() && !near.count(key(static_cast<std::int64_t>(std::floor(p.x() / kCell)),
                                           static_cast<std::int64_t>(std::floor(p.y() / kCell)))))
      continue;
    kept.points.push_back(p);
    kept.intensity.push_back(prior.cloud.intensity[i]);
  }
  grid.add(kept, Pose::Identity(), map, options_.max_points);
  if (map.points.size() >= options_.max_points) capped_ = true;
  ++frames_done_;
}

}  // namespace lidarloc::viewer
