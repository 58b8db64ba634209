#include "app/viewer/plot_range.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidarloc::viewer {

double PlotRange::fraction(double value) const {
  if (!log) return (value - lo) / (hi - lo);
  if (value <= lo) return 0;
  return (std::log(value) - std::log(lo)) / (std::log(hi) - std::log(lo));
}

std::optional<PlotRange> plotRange(const std::vector<const std::vector<double>*>& series, bool log_when_spread) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo = kInf, hi = -kInf;
  double smallest_positive_max = kInf, smallest_positive = kInf;
  for (const std::vector<double>* values : series) {
    double series_max = -kInf;
    for (double v : *values) {
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v), hi = std::max(hi, v), series_max = std::max(series_max, v);
      if (v > 0) smallest_positive = std::min(smallest_positive, v);
    }
    if (series_max > 0) smallest_positive_max = std::min(smallest_positive_max, series_max);
  }
  if (!std::isfinite(lo)) return std::nullopt;
  PlotRange range;
  if (log_when_spread && hi > kLogSpread * smallest_positive_max) {
    // A factor of 1000 below the smallest method's largest error is detail enough.
    range.log = true;
    range.lo = std::max(smallest_positive, smallest_positive_max * 1e-3) / 1.2;
    range.hi = hi * 1.2;
    return range;
  }
  if (hi - lo < 1e-9) lo -= 0.5, hi += 0.5;
  const double pad = 0.05 * (hi - lo);
  range.lo = lo - pad, range.hi = hi + pad;
  return range;
}

}  // namespace lidarloc::viewer
