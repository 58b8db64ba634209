#pragma once
// The prior map in square tiles, so that only the part around the vehicle is loaded
// into a search structure: memory and start-up stay independent of the map's size.
// Internal to the localization library.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "pipeline/recording/point_cloud.h"
#include "pipeline/registration/odometry/local_map.h"

namespace lidarloc {

// [m] edge of the square tiles in which the map is loaded around the vehicle.
inline constexpr double kMapTileSize = 25.0;

class MapTiles {
 public:
  using Loaded = std::unordered_set<std::uint64_t>;  // tiles in a search structure

  // cloud: the map's points, which must outlive the tiles.
  MapTiles(const PointCloud& cloud, double tile_size);

  // Loads the tiles whose centre lies within `radius` of `position` (in x and y) into
  // `map`, and forgets those beyond radius + one tile (dropping the map's voxels beyond
  // radius + two tiles). Points already in the map are not added twice (the map keeps
  // its points apart), so a tile loaded again is harmless.
  void update(const Eigen::Vector3f& position, float radius, odometry::LocalMap& map, Loaded& loaded) const;

  std::size_t memoryBytes() const;

 private:
  std::int32_t cell(float v) const;
  static std::uint64_t pack(std::int32_t x, std::int32_t y);
  float centreDistance(std::uint64_t key, const Eigen::Vector3f& position) const;

  const PointCloud& cloud_;
  double size_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> tiles_;
};

}  // namespace lidarloc
