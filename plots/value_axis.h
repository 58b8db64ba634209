#pragma once
// Axes that stay readable when one method diverges (a method's ATE 70 m beside others'
// centimetres). Positive magnitudes (ATE, drift, rate) that span more than kLogSpan get a
// log axis; signed values over time (positions, errors) keep a linear axis fitted to the
// series that stay within kLogSpan of the others, and the rest are drawn clipped at its
// edge with a note on the panel naming them and how far they go.
#include <string>
#include <utility>
#include <vector>

#include "viz/figure.h"

namespace lidarloc::plots {

// printf of one number, for ticks, labels and notes: formatValue("%.3g", 0.0961).
std::string formatValue(const char* pattern, double value);

// Values spanning more than this ratio get a log axis (or, signed, are clipped).
inline constexpr double kLogSpan = 30.0;

// A value axis for positive magnitudes: linear, or log10 with ticks at 1, 2 and 5 of
// each decade when the values span more than kLogSpan. On a log axis the decade at or
// below the smallest value maps to 0, so that bars rise from the axis' foot.
class ValueAxis {
 public:
  ValueAxis(const std::vector<double>& values, const std::string& label);
  // Where a value goes on the axis (values at or below 0 go to the foot of a log axis).
  double operator()(double value) const;
  bool logarithmic() const { return log_; }
  // Label and, when logarithmic, the ticks (placed in axis coordinates) and a range
  // from the foot to a little over the largest value.
  const viz::Axis& axis() const { return axis_; }

 private:
  bool log_ = false;
  double foot_ = 0;  // log10 of the value at the axis' foot
  viz::Axis axis_;
};

// Fits the y axis of a chart of signed series: series[0, keep) are the reference (and
// its markers), always shown; series[keep + i] is names[i]'s. A series strays by how far
// its values leave the reference's range (all of it, without a reference); those that
// stray more than kLogSpan times the median (at least `resolution`) are drawn clipped at
// the edge of a range fitted to the rest, with a note on the panel: "<name> leaves the
// plot (to <value> <unit>)". Returns the names clipped.
std::vector<std::string> clipDivergedSeries(viz::ChartPanel& chart, std::size_t keep,
                                            const std::vector<std::string>& names, double resolution,
                                            const std::string& unit);

}  // namespace lidarloc::plots
