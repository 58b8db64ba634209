#include "pipeline/registration/odometry/voxel_index.h"

#include <algorithm>
#include <utility>

namespace lidarloc::odometry {

void VoxelIndex::allocate(std::size_t capacity) {
  std::size_t n = 16;
  int bits = 4;
  while (n < capacity) {
    n <<= 1;
    ++bits;
  }
  slots_.assign(n, Slot{});
  mask_ = n - 1;
  shift_ = 64 - bits;
  size_ = 0;
}

void VoxelIndex::clear(std::size_t expected) {
  const std::size_t wanted = std::max<std::size_t>(2 * expected, 16);
  if (wanted > slots_.size()) {
    allocate(wanted);
  } else {
    std::fill(slots_.begin(), slots_.end(), Slot{});
    size_ = 0;
  }
}

void VoxelIndex::grow() {
  std::vector<Slot> old = std::move(slots_);
  allocate(2 * old.size());
  for (const Slot& s : old)
    if (s.key != kEmpty) findOrInsert(s.key, s.value);
}

void VoxelIndex::assign(VoxelKey key, std::uint32_t value) {
  for (std::size_t i = home(key);; i = (i + 1) & mask_) {
    if (slots_[i].key == key) {
      slots_[i].value = value;
      return;
    }
    if (slots_[i].key == kEmpty) return;
  }
}

void VoxelIndex::erase(VoxelKey key) {
  std::size_t hole = home(key);
  while (slots_[hole].key != key) {
    if (slots_[hole].key == kEmpty) return;
    hole = (hole + 1) & mask_;
  }
  // Backward-shift deletion: pull later entries of the probe run into the hole when
  // their home position does not lie cyclically in (hole, current].
  for (std::size_t i = (hole + 1) & mask_; slots_[i].key != kEmpty; i = (i + 1) & mask_) {
    const std::size_t h = home(slots_[i].key);
    const bool stays = hole <= i ? (hole < h && h <= i) : (hole < h || h <= i);
    if (!stays) {
      slots_[hole] = slots_[i];
      hole = i;
    }
  }
  slots_[hole] = Slot{};
  --size_;
}

}  // namespace lidarloc::odometry
