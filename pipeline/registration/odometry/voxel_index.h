#pragma once
// A flat open-addressing hash table from voxel key (pipeline/geometry/voxel_key.h)
// to a 32-bit index. Linear probing over one contiguous array keeps lookups to one or two
// cache lines; erase uses backward shifting, so the table never fills with tombstones.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/geometry/voxel_key.h"

namespace lidarloc::odometry {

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
