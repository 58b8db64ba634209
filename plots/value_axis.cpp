#include "plots/value_axis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace lidarloc::plots {
namespace {

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

std::string formatValue(const char* pattern, double value) {
  char text[64];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

ValueAxis::ValueAxis(const std::vector<double>& values, const std::string& label) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (double v : values)
    if (std::isfinite(v) && v > 0) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  log_ = std::isfinite(lo) && hi / lo > kLogSpan;
  axis_.label = log_ ? label + ", log scale" : label;
  if (!log_) return;
  foot_ = std::floor(std::log10(lo));
  for (int decade = static_cast<int>(foot_); decade <= std::ceil(std::log10(hi)); ++decade)
    for (double step : {1.0, 2.0, 5.0}) {
      const double tick = step * std::pow(10.0, decade);
      if (tick <= hi * 2) axis_.ticks.emplace_back(std::log10(tick) - foot_, formatValue("%g", tick));
    }
  axis_.range = std::make_pair(0.0, (std::log10(hi) - foot_) * 1.08);
}

double ValueAxis::operator()(double value) const {
  if (!log_) return value;
  return value > 0 ? std::max(0.0, std::log10(value) - foot_) : 0.0;
}

std::vector<std::string> clipDivergedSeries(viz::ChartPanel& chart, std::size_t keep,
                                            const std::vector<std::string>& names, double resolution,
                                            const std::string& unit) {
  const auto finite = [](const viz::Series& s, auto&& visit) {
    for (double v : s.y)
      if (std::isfinite(v)) visit(v);
  };
  double ref_lo = std::numeric_limits<double>::infinity(), ref_hi = -ref_lo;
  for (std::size_t k = 0; k < keep && k < chart.series.size(); ++k)
    finite(chart.series[k], [&](double v) { ref_lo = std::min(ref_lo, v), ref_hi = std::max(ref_hi, v); });
  if (!std::isfinite(ref_lo)) ref_lo = ref_hi = 0;
  std::vector<double> strays;
  for (std::size_t i = 0; i < names.size() && keep + i < chart.series.size(); ++i) {
    double stray = 0;
    finite(chart.series[keep + i], [&](double v) { stray = std::max({stray, v - ref_hi, ref_lo - v}); });
    strays.push_back(stray);
  }
  if (strays.size() < 2 && keep == 0) return {};
  const double limit = kLogSpan * std::max(strays.empty() ? 0.0 : median(strays), resolution);
  std::vector<std::string> clipped;
  double lo = keep ? ref_lo : std::numeric_limits<double>::infinity(), hi = keep ? ref_hi : -lo;
  for (std::size_t i = 0; i < strays.size(); ++i)
    if (strays[i] <= limit)
      finite(chart.series[keep + i], [&](double v) { lo = std::min(lo, v), hi = std::max(hi, v); });
  for (std::size_t i = 0; i < strays.size(); ++i) {
    if (strays[i] <= limit) continue;
    double farthest = 0;
    finite(chart.series[keep + i], [&](double v) {
      if (v > hi || v < lo)
        farthest = std::abs(v - 0.5 * (lo + hi)) > std::abs(farthest - 0.5 * (lo + hi)) ? v : farthest;
    });
    chart.notes.push_back(names[i] + " leaves the plot (to " + formatValue("%.4g", farthest) + " " + unit + ")");
    clipped.push_back(names[i]);
  }
  if (clipped.empty() || !std::isfinite(lo)) return clipped;
  const double margin = std::max(0.06 * (hi - lo), 0.5 * resolution);
  chart.y_axis.range = std::make_pair(lo - margin, hi + margin);
  return clipped;
}

}  // namespace lidarloc::plots
