#include "viz/palette.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace lidarloc::viz {
namespace {

constexpr Color rgb(unsigned hex) {
  return {((hex >> 16) & 0xff) / 255.f, ((hex >> 8) & 0xff) / 255.f, (hex & 0xff) / 255.f};
}

// Evenly spaced stops of each map (matplotlib's viridis and plasma, Google's turbo),
// interpolated linearly in between.
constexpr unsigned kViridis[] = {0x440154, 0x482878, 0x3e4989, 0x31688e, 0x26828e,
                                 0x1f9e89, 0x35b779, 0x6ece58, 0xb5de2b, 0xfde725};
constexpr unsigned kPlasma[] = {0x0d0887, 0x46039f, 0x7201a8, 0x9c179e, 0xbd3786,
                                0xd8576b, 0xed7953, 0xfb9f3a, 0xfdca26, 0xf0f921};
constexpr unsigned kTurbo[] = {0x30123b, 0x4145ab, 0x4675ed, 0x39a2fc, 0x1bcfd4, 0x24eca6, 0x61fc6c, 0xa4fc3b,
                               0xd1e834, 0xf3c63a, 0xfe9b2d, 0xf36315, 0xd93806, 0xb11901, 0x7a0402};

template <std::size_t N>
Color interpolate(const unsigned (&stops)[N], double t) {
  const double position = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (N - 1);
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(position), N - 2);
  const float f = static_cast<float>(position - i);
  const Color a = rgb(stops[i]), b = rgb(stops[i + 1]);
  return {a.r + (b.r - a.r) * f, a.g + (b.g - a.g) * f, a.b + (b.b - a.b) * f};
}

}  // namespace

Color referenceColor() { return {0.f, 0.f, 0.f}; }

Color methodColor(std::size_t index) {
  static constexpr std::array<unsigned, 8> kColors = {0x0072b2, 0xd55e00, 0x009e73, 0xcc79a7,
                                                      0xe69f00, 0x56b4e9, 0x8c564b, 0x7f7f7f};
  return rgb(kColors[index % kColors.size()]);
}

Color scanColor(std::size_t index) {
  static constexpr std::array<unsigned, 2> kColors = {0x1f5fbf, 0xe8590c};
  return rgb(kColors[index % kColors.size()]);
}

Color mapColor(ColorMap map, double t) {
  switch (map) {
    case ColorMap::Plasma:
      return interpolate(kPlasma, t);
    case ColorMap::Turbo:
      return interpolate(kTurbo, t);
    case ColorMap::Viridis:
      break;
  }
  return interpolate(kViridis, t);
}

}  // namespace lidarloc::viz
