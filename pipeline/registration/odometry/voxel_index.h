#pragma once
// Integer voxel coordinates and a flat open-addressing hash table from voxel to a
// 32-bit index. Linear probing over one contiguous array keeps lookups to one or two
// cache lines; erase uses backward shifting, so the table never fills with tombstones.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace lidarloc::odometry {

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
  auto axis = [key](int shift) { return static_cast<std::int32_t>(static_cast<std::uint32_t>(key >> shift) << 11) >> 11; };
  return {axis(0), axis(21), axis(42)};
}

inline Eigen::Vector3i voxelOf(const Eigen::Vector3f& p, float inverse_size) {
  return {floorToInt(p.x() * inverse_size), floorToInt(p.y() * inverse_size), floorToInt(p.z() * inverse_size)};
}

inline VoxelKey keyOf(const Eigen::Vector3f& p, float inverse_size) {
  return packVoxel(floorToInt(p.x() * inverse_size), floorToInt(p.y() * inverse_size),
                   floorToInt(p.z() * inverse_size));
}

class VoxelIndex {
 public:
  static constexpr std::uint32_t kAbsent = 0xFFFFFFFFu;

  // Empties the table, keeping (or growing to) room for `expected` entries.
  void clear(std::size_t expected = 0);
  std::size_t size() const { return size_; }
  std::size_t memoryBytes() const { return slots_.capacity() * sizeof(Slot); }

  std::uint32_t find(VoxelKey key) const {
    for (std::size_t i = home(key);; i = (i + 1) & mask_) {
      const Slot& s = slots_[i];
      if (s.key == key) return s.value;
      if (s.key == kEmpty) return kAbsent;
    }
  }
  // Returns the value stored for key, or stores value_if_new and returns kAbsent.
  std::uint32_t findOrInsert(VoxelKey key, std::uint32_t value_if_new) {
    if (2 * (size_ + 1) > slots_.size()) grow();
    for (std::size_t i = home(key);; i = (i + 1) & mask_) {
      Slot& s = slots_[i];
      if (s.key == key) return s.value;
      if (s.key == kEmpty) {
        s = {key, value_if_new};
        ++size_;
        return kAbsent;
      }
    }
  }
  // Changes the value of a key that is present.
  void assign(VoxelKey key, std::uint32_t value);
  void erase(VoxelKey key);

 private:
  static constexpr VoxelKey kEmpty = ~VoxelKey{0};  // packVoxel never sets bit 63
  struct Slot {
    VoxelKey key = kEmpty;
    std::uint32_t value = kAbsent;
  };

  std::size_t home(VoxelKey key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);  // Fibonacci hashing
  }
  void grow();
  void allocate(std::size_t capacity);

  std::vector<Slot> slots_ = std::vector<Slot>(16);
  std::size_t mask_ = 15;
  int shift_ = 60;
  std::size_t size_ = 0;
};

}  // namespace lidarloc::odometry
