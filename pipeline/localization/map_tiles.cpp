#include "pipeline/localization/map_tiles.h"

#include <cmath>
#include <iterator>

namespace lidarloc {
namespace {
// What a tile costs beside its point indices, about: libstdc++'s hash node (the next
// pointer, the key and the index vector's three pointers, 40 bytes) as malloc rounds it
// (48), and its bucket's pointer (8; about a bucket a tile).
constexpr std::size_t kBytesPerTile = 56;
}  // namespace

MapTiles::MapTiles(const PointCloud& cloud, double tile_size) : cloud_(cloud), size_(tile_size) {
  for (std::uint32_t i = 0; i < cloud.points.size(); ++i)
    tiles_[pack(cell(cloud.points[i].x()), cell(cloud.points[i].y()))].push_back(i);
}

void MapTiles::update(const Eigen::Vector3f& position, float radius, odometry::LocalMap& map, Loaded& loaded) const {
  const float keep = radius + static_cast<float>(size_);
  for (auto it = loaded.begin(); it != loaded.end();)
    it = centreDistance(*it, position) > keep ? loaded.erase(it) : std::next(it);
  map.removeFarFrom(position, keep + static_cast<float>(size_));
  const auto reach = static_cast<std::int32_t>(std::ceil(radius / size_)) + 1;
  const std::int32_t cx = cell(position.x()), cy = cell(position.y());
  std::vector<Eigen::Vector3f> points;
  for (std::int32_t x = cx - reach; x <= cx + reach; ++x)
    for (std::int32_t y = cy - reach; y <= cy + reach; ++y) {
      const std::uint64_t key = pack(x, y);
      const auto tile = tiles_.find(key);
      if (tile == tiles_.end() || loaded.count(key) || centreDistance(key, position) > radius) continue;
      for (std::uint32_t i : tile->second) points.push_back(cloud_.points[i]);
      loaded.insert(key);
    }
  if (!points.empty()) map.add(points);
}

std::size_t MapTiles::memoryBytes() const {
  std::size_t bytes = tiles_.size() * kBytesPerTile;
  for (const auto& [key, indices] : tiles_) bytes += indices.capacity() * sizeof(std::uint32_t);
  return bytes;
}

std::int32_t MapTiles::cell(float v) const { return static_cast<std::int32_t>(std::floor(v / size_)); }

std::uint64_t MapTiles::pack(std::int32_t x, std::int32_t y) {
  return static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) << 32 | static_cast<std::uint32_t>(y);
}

float MapTiles::centreDistance(std::uint64_t key, const Eigen::Vector3f& position) const {
  const auto x = static_cast<std::int32_t>(static_cast<std::uint32_t>(key >> 32));
  const auto y = static_cast<std::int32_t>(static_cast<std::uint32_t>(key));
  const Eigen::Vector2d centre((x + 0.5) * size_, (y + 0.5) * size_);
  return static_cast<float>((centre - position.head<2>().cast<double>()).norm());
}

}  // namespace lidarloc
