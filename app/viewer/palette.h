#pragma once
// The viewer's colours: the figures' palette (viz/palette.h: reference black, one
// fixed colour per method by its position in the run) and colour maps for clouds.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "viz/palette.h"

namespace lidarloc::viewer {

using viz::methodColor;
using viz::referenceColor;
using viz::scanColor;  // 0 = target (the later scan), 1 = source (moved onto it)

viz::Color mapColor();  // the accumulated map when clouds are coloured by scan

enum class PointColoring { Height, Intensity, Scan };

// The 2nd and 98th percentiles of values (robust to a few outliers).
std::pair<float, float> robustRange(const std::vector<float>& values);

}  // namespace lidarloc::viewer
