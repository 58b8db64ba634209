#include "app/viewer/palette.h"

#include <algorithm>
#include <array>

namespace lidarloc::viewer {
namespace {

constexpr Rgb hexColor(unsigned hex) {
  return {((hex >> 16) & 0xff) / 255.f, ((hex >> 8) & 0xff) / 255.f, (hex & 0xff) / 255.f};
}

// The figures' palette (viz/palette.cpp): Okabe-Ito, safe for colour-blind readers.
constexpr std::array<unsigned, 8> kMethodColors = {0x0072b2, 0xd55e00, 0x009e73, 0xcc79a7,
                                                   0xe69f00, 0x56b4e9, 0x8c564b, 0x7f7f7f};
constexpr std::array<unsigned, 2> kScanColors = {0x1f5fbf, 0xe8590c};

// Viridis sampled at nine evenly spaced points; linear in between.
constexpr std::array<Rgb, 9> kViridis = {{{0.267f, 0.005f, 0.329f},
                                          {0.278f, 0.175f, 0.483f},
                                          {0.230f, 0.322f, 0.546f},
                                          {0.173f, 0.449f, 0.558f},
                                          {0.128f, 0.567f, 0.551f},
                                          {0.153f, 0.683f, 0.502f},
                                          {0.361f, 0.787f, 0.388f},
                                          {0.667f, 0.862f, 0.196f},
                                          {0.993f, 0.906f, 0.144f}}};

}  // namespace

Rgb methodColor(std::size_t method_index) { return hexColor(kMethodColors[method_index % kMethodColors.size()]); }
Rgb referenceColor() { return {0.f, 0.f, 0.f}; }
Rgb scanColor(std::size_t index) { return hexColor(kScanColors[index % kScanColors.size()]); }
Rgb mapColor() { return {0.62f, 0.62f, 0.62f}; }

std::vector<std::uint8_t> viridisColors(const std::vector<float>& values, float lo, float hi) {
  std::vector<std::uint8_t> rgb(values.size() * 3);
  const float span = hi > lo ? hi - lo : 1.f;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const float t = std::clamp((values[i] - lo) / span, 0.f, 1.f) * (kViridis.size() - 1);
    const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(t), kViridis.size() - 2);
    const float f = t - k;
    const Rgb& a = kViridis[k];
    const Rgb& b = kViridis[k + 1];
    rgb[3 * i + 0] = static_cast<std::uint8_t>(255.f * (a.r + f * (b.r - a.r)) + 0.5f);
    rgb[3 * i + 1] = static_cast<std::uint8_t>(255.f * (a.g + f * (b.g - a.g)) + 0.5f);
    rgb[3 * i + 2] = static_cast<std::uint8_t>(255.f * (a.b + f * (b.b - a.b)) + 0.5f);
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
