#pragma once
// Degrees and radians: the one pair of conversion factors. angle_in_degrees *
// kRadiansPerDegree is in radians; angle_in_radians * kDegreesPerRadian in degrees.
#include <cmath>

namespace lidarloc {

inline constexpr double kRadiansPerDegree = M_PI / 180.0;
inline constexpr double kDegreesPerRadian = 180.0 / M_PI;

}  // namespace lidarloc
