#pragma once
// The viewer's colours: the figures' palette (reference black, one fixed colour per
// method by its position in the run) and the colour map of point clouds.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace lidarloc::viewer {

struct Rgb {
  float r = 0, g = 0, b = 0;  // each in [0, 1]
};

// One fixed colour per method, in the order the methods are listed; the reference
// (ground truth) always in its own colour.
Rgb methodColor(std::size_t method_index);
Rgb referenceColor();
Rgb mapColor();  // the accumulated map when clouds are coloured by scan
// The two scans of a pair: 0 = target (the later scan), 1 = source (moved onto it).
Rgb scanColor(std::size_t index);

enum class PointColoring { Height, Intensity, Scan };

// Colours for values on the viridis scale over [lo, hi] (clamped).
std::vector<std::uint8_t> viridisColors(const std::vector<float>& values, float lo, float hi);
// The 2nd and 98th percentiles of values (robust to a few outliers).
std::pair<float, float> robustRange(const std::vector<float>& values);

}  // namespace lidarloc::viewer
