#include "app/viewer/palette.h"

#include <algorithm>
#include <array>

namespace lidarloc::viewer {

Rgb mapColor() { return {0.62f, 0.62f, 0.62f}; }

std::vector<std::uint8_t> viridisColors(const std::vector<float>& values, float lo, float hi) {
  // A table of the map saves an interpolation per point (maps have millions).
  constexpr int kLevels = 256;
  static const std::array<std::array<std::uint8_t, 3>, kLevels> table = [] {
    std::array<std::array<std::uint8_t, 3>, kLevels> t{};
    for (int i = 0; i < kLevels; ++i) {
      const viz::Color c = viz::mapColor(viz::ColorMap::Viridis, i / double(kLevels - 1));
      t[i] = {static_cast<std::uint8_t>(c.r * 255 + 0.5f), static_cast<std::uint8_t>(c.g * 255 + 0.5f),
              static_cast<std::uint8_t>(c.b * 255 + 0.5f)};
    }
    return t;
  }();
  std::vector<std::uint8_t> rgb(values.size() * 3);
  const float to_level = (kLevels - 1) / (hi > lo ? hi - lo : 1.f);
  for (std::size_t i = 0; i < values.size(); ++i) {
    const int level = static_cast<int>(std::clamp((values[i] - lo) * to_level, 0.f, float(kLevels - 1)) + 0.5f);
    std::copy(table[level].begin(), table[level].end(), &rgb[3 * i]);
  }
  return rgb;
}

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
