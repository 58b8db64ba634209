#pragma once
// The vertical range of a time plot. Error plots switch to a log scale when the
// methods' errors lie decades apart, so that one method that diverged does not flatten
// the others' curves into the bottom pixel row.
#include <optional>
#include <vector>

namespace lidarloc::viewer {

struct PlotRange {
  double lo = 0, hi = 1;  // the values at the bottom and top (log scale: both > 0)
  bool log = false;
  // 0 at the bottom, 1 at the top; values at or below zero on a log scale sit at the bottom.
  double fraction(double value) const;
};

// The range of the finite values of series (each one per time), padded by 5 %; none
// when there is no finite value. With log_when_spread, a log scale when the largest
// of the series' maxima is more than kLogSpread times the smallest positive one.
constexpr double kLogSpread = 20.0;
std::optional<PlotRange> plotRange(const std::vector<const std::vector<double>*>& series, bool log_when_spread);

}  // namespace lidarloc::viewer
