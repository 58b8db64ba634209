#pragma once
// Integer voxel coordinates of points and their packing into one 64-bit key: the one
// voxel key of the odometry's hash, the viewer's map and the map figures.
#include <Eigen/Core>
#include <cstdint>

namespace lidarloc {

// 21 bits per axis, offset binary, in one 64-bit word. Coordinates wrap every 2^21
// voxels (1000 km at 0.5 m): harmless for a map that only covers the sensor's range.
using VoxelKey = std::uint64_t;

inline std::int32_t floorToInt(float v) {
  const auto i = static_cast<std::int32_t>(v);
  return i - (v < static_cast<float>(i));
}

inline VoxelKey packVoxel(std::int32_t x, std::int32_t y, std::int32_t z) {
  constexpr std::uint32_t kMask = (1u << 21) - 1;
  return static_cast<VoxelKey>(static_cast<std::uint32_t>(x) & kMask) |
         static_cast<VoxelKey>(static_cast<std::uint32_t>(y) & kMask) << 21 |
         static_cast<VoxelKey>(static_cast<std::uint32_t>(z) & kMask) << 42;
}

inline Eigen::Vector3i unpackVoxel(VoxelKey key) {
  // Sign-extends each 21-bit field.
  auto axis = [key](int shift) {
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(key >> shift) << 11) >> 11;
  };
  return {axis(0), axis(21), axis(42)};
}

inline Eigen::Vector3i voxelOf(const Eigen::Vector3f& p, float inverse_size) {
  return {floorToInt(p.x() * inverse_size), floorToInt(p.y() * inverse_size), floorToInt(p.z() * inverse_size)};
}

inline VoxelKey keyOf(const Eigen::Vector3f& p, float inverse_size) {
  return packVoxel(floorToInt(p.x() * inverse_size), floorToInt(p.y() * inverse_size),
                   floorToInt(p.z() * inverse_size));
}

}  // namespace lidarloc
