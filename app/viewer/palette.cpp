#include "app/viewer/palette.h"

#include <algorithm>
#include <array>

namespace lidarloc::viewer {

viz::Color mapColor() { return {0.62f, 0.62f, 0.62f}; }

std::pair<float, float> robustRange(const std::vector<float>& values) {
  if (values.empty()) return {0.f, 1.f};
  std::vector<float> sorted = values;
  const std::size_t lo = sorted.size() * 2 / 100;
  const std::size_t hi = std::min(sorted.size() - 1, sorted.size() * 98 / 100);
  std::nth_element(sorted.begin(), sorted.begin() + lo, sorted.end());
  const float low = sorted[lo];
  std::nth_element(sorted.begin(), sorted.begin() + hi, sorted.end());
  const float high = sorted[hi];
  return {low, high > low ? high : low + 1.f};
}

}  // namespace lidarloc::viewer
