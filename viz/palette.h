#pragma once
// The colours of lidarloc's figures and views: the reference is always black, each
// method has its own colour (by its position in the run's method list, the same in
// every figure of a report and in the viewer), and colour maps for scalars.
#include <cstddef>

#include "viz/figure.h"

namespace lidarloc::viz {

Color referenceColor();
// Okabe-Ito colours (safe for colour-blind readers), then a few more; cycles after.
Color methodColor(std::size_t index);
// Two scans of a pair: 0 = target (the later scan), 1 = source (moved onto it).
Color scanColor(std::size_t index);

// The colour at t in [0, 1] (clamped) of a perceptual colour map.
Color mapColor(ColorMap map, double t);

}  // namespace lidarloc::viz
