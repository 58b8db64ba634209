#include "plots/sweep_figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <set>

#include "pipeline/common/error.h"
#include "plots/value_axis.h"
#include "viz/palette.h"

namespace lidarloc::plots {
namespace {

// The linear-interpolated quantile q of sorted values.
double quantile(const std::vector<double>& sorted, double q) {
  const double at = q * static_cast<double>(sorted.size() - 1);
  const std::size_t below = static_cast<std::size_t>(std::floor(at));
  const std::size_t above = std::min(sorted.size() - 1, below + 1);
  return sorted[below] + (at - static_cast<double>(below)) * (sorted[above] - sorted[below]);
}

struct Metric {
  const char* title;
  const char* label;
  std::function<double(const SweepCell&)> value;
};

const std::vector<Metric>& metrics() {
  static const std::vector<Metric> kMetrics = {
      {"accuracy: ATE RMSE (lower is better)", "ATE RMSE [m]", [](const SweepCell& c) { return c.ate_rmse_m; }},
      {"drift: KITTI translation error (lower is better)", "drift [%]",
       [](const SweepCell& c) { return c.drift_t_percent; }},
      {"speed: processing rate (higher is better)", "rate [Hz]", [](const SweepCell& c) { return c.hz; }},
  };
  return kMetrics;
}

viz::Series line(std::vector<double> x, std::vector<double> y, viz::Color color, float width,
                 viz::LineStyle style = viz::LineStyle::Solid) {
  viz::Series s;
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = color;
  s.width = width;
  s.line = style;
  return s;
}

// The parameter sets in the cells' order, and the methods in theirs.
std::vector<std::pair<std::string, std::string>> parameterSets(const std::vector<SweepCell>& cells) {
  std::vector<std::pair<std::string, std::string>> sets;
  for (const SweepCell& c : cells)
    if (std::find(sets.begin(), sets.end(), std::make_pair(c.method, c.parameter_set)) == sets.end())
      sets.emplace_back(c.method, c.parameter_set);
  return sets;
}

std::vector<std::string> methodsOf(const std::vector<SweepCell>& cells) {
  std::vector<std::string> methods;
  for (const SweepCell& c : cells)
    if (std::find(methods.begin(), methods.end(), c.method) == methods.end()) methods.push_back(c.method);
  return methods;
}

std::vector<double> finiteValues(const std::vector<SweepCell>& cells, const Metric& metric,
                                 const std::function<bool(const SweepCell&)>& keep) {
  std::vector<double> values;
  for (const SweepCell& c : cells)
    if (c.ok && keep(c) && std::isfinite(metric.value(c))) values.push_back(metric.value(c));
  std::sort(values.begin(), values.end());
  return values;
}

std::vector<viz::LegendEntry> methodLegend(const std::vector<std::string>& methods) {
  std::vector<viz::LegendEntry> legend;
  for (std::size_t m = 0; m < methods.size(); ++m) legend.push_back({methods[m], viz::methodColor(m)});
  return legend;
}

// The parameter values some cell of the method gives, sorted.
std::vector<double> valuesOf(const std::vector<SweepCell>& cells, const std::string& method,
                             const std::string& parameter) {
  std::set<double> values;
  for (const SweepCell& c : cells) {
    const auto it = c.parameters.find(parameter);
    if (c.method == method && it != c.parameters.end()) values.insert(it->second);
  }
  return {values.begin(), values.end()};
}

}  // namespace

viz::Figure sweepBoxFigure(const std::vector<SweepCell>& cells, const std::string& subtitle) {
  const auto sets = parameterSets(cells);
  const auto methods = methodsOf(cells);
  if (sets.empty()) throw Error("a sweep figure needs cells");
  viz::Figure figure;
  figure.title = "Sweep: each parameter set over its recordings";
  figure.subtitle = subtitle;
  figure.legend = methodLegend(methods);
  figure.columns = 1;
  for (const Metric& metric : metrics()) {
    const std::vector<double> all = finiteValues(cells, metric, [](const SweepCell&) { return true; });
    if (all.empty()) continue;
    const ValueAxis y(all, metric.label);
    viz::ChartPanel chart;
    chart.title = metric.title;
    chart.y_axis = y.axis();
    for (std::size_t i = 0; i < sets.size(); ++i) {
      const auto& [method, set] = sets[i];
      const double x = static_cast<double>(i);
      const auto of_set = [&, m = method, p = set](const SweepCell& c) {
        return c.method == m && c.parameter_set == p;
      };
      const std::size_t failed = static_cast<std::size_t>(
          std::count_if(cells.begin(), cells.end(), [&](const SweepCell& c) { return of_set(c) && !c.ok; }));
      // A line each: the method, its parameters, the cells that failed.
      std::string parameters = set;
      std::replace(parameters.begin(), parameters.end(), ' ', '\n');
      chart.x_axis.ticks.emplace_back(
          x, method + "\n" + parameters + (failed ? "\n" + std::to_string(failed) + " failed" : ""));
      const std::vector<double> v = finiteValues(cells, metric, of_set);
      if (v.empty()) continue;
      const viz::Color color = viz::methodColor(
          static_cast<std::size_t>(std::find(methods.begin(), methods.end(), method) - methods.begin()));
      const double q1 = y(quantile(v, 0.25)), median = y(quantile(v, 0.5)), q3 = y(quantile(v, 0.75));
      constexpr double kHalf = 0.3;
      chart.series.push_back(
          line({x - kHalf, x + kHalf, x + kHalf, x - kHalf, x - kHalf}, {q1, q1, q3, q3, q1}, color, 2.5f));
      chart.series.push_back(line({x - kHalf, x + kHalf}, {median, median}, color, 5.f));
      chart.series.push_back(line({x, x}, {y(v.front()), q1}, color, 2.f));
      chart.series.push_back(line({x, x}, {q3, y(v.back())}, color, 2.f));
      viz::Series dots = line(std::vector<double>(v.size(), x), {}, color, 0.f, viz::LineStyle::None);
      for (double value : v) dots.y.push_back(y(value));
      dots.marker = viz::MarkerStyle::Circle;
      dots.marker_size = 6.f;
      chart.series.push_back(std::move(dots));
    }
    chart.x_axis.range = std::make_pair(-0.6, static_cast<double>(sets.size()) - 0.4);
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

viz::Figure sweepSensitivityFigure(const std::vector<SweepCell>& cells, const std::string& parameter,
                                   const std::string& subtitle) {
  const auto methods = methodsOf(cells);
  viz::Figure figure;
  figure.title = "Sweep: sensitivity to " + parameter;
  figure.subtitle = subtitle + " — median over the other inputs, dashed: 10th to 90th percentile";
  figure.columns = 1;
  for (std::size_t m = 0; m < methods.size(); ++m)
    if (valuesOf(cells, methods[m], parameter).size() >= 2) figure.legend.push_back({methods[m], viz::methodColor(m)});
  for (const Metric& metric : metrics()) {
    const auto has_parameter = [&](const SweepCell& c) { return c.parameters.count(parameter) > 0; };
    const std::vector<double> all = finiteValues(cells, metric, has_parameter);
    if (all.empty()) continue;
    const ValueAxis y(all, metric.label);
    viz::ChartPanel chart;
    chart.title = metric.title;
    chart.y_axis = y.axis();
    chart.x_axis.label = parameter;
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const std::vector<double> values = valuesOf(cells, methods[m], parameter);
      if (values.size() < 2) continue;
      viz::Series median = line({}, {}, viz::methodColor(m), 3.f),
                  p10 = line({}, {}, viz::methodColor(m), 1.5f, viz::LineStyle::Dashed), p90 = p10;
      median.marker = viz::MarkerStyle::Circle;
      for (double value : values) {
        const std::vector<double> v = finiteValues(cells, metric, [&](const SweepCell& c) {
          const auto it = c.parameters.find(parameter);
          return c.method == methods[m] && it != c.parameters.end() && it->second == value;
        });
        if (v.empty()) continue;
        for (viz::Series* s : {&median, &p10, &p90}) s->x.push_back(value);
        median.y.push_back(y(quantile(v, 0.5)));
        p10.y.push_back(y(quantile(v, 0.1)));
        p90.y.push_back(y(quantile(v, 0.9)));
      }
      for (viz::Series* s : {&p10, &p90, &median}) chart.series.push_back(std::move(*s));
    }
    figure.panels.push_back(std::move(chart));
  }
  return figure;
}

viz::Figure sweepHeatMapFigure(const std::vector<SweepCell>& cells, const std::string& method,
                               const std::string& x_parameter, const std::string& y_parameter,
                               const std::string& subtitle) {
  const std::vector<double> xs = valuesOf(cells, method, x_parameter), ys = valuesOf(cells, method, y_parameter);
  std::vector<double> medians;
  viz::Series squares = line({}, {}, {}, 0.f, viz::LineStyle::None);
  squares.marker = viz::MarkerStyle::Square;
  squares.marker_size = std::min(200.f, 700.f / static_cast<float>(std::max(xs.size(), ys.size())));
  for (std::size_t i = 0; i < xs.size(); ++i)
    for (std::size_t j = 0; j < ys.size(); ++j) {
      const std::vector<double> v = finiteValues(cells, metrics()[0], [&](const SweepCell& c) {
        const auto x = c.parameters.find(x_parameter), y = c.parameters.find(y_parameter);
        return c.method == method && x != c.parameters.end() && y != c.parameters.end() && x->second == xs[i] &&
               y->second == ys[j];
      });
      if (v.empty()) continue;
      squares.x.push_back(static_cast<double>(i));
      squares.y.push_back(static_cast<double>(j));
      medians.push_back(quantile(v, 0.5));
    }
  const ValueAxis scale(medians, "median ATE RMSE [m]");
  for (double m : medians) squares.values.push_back(scale(m));
  viz::ChartPanel chart;
  chart.title = method + ": median ATE RMSE over " + x_parameter + " x " + y_parameter;
  chart.x_axis.label = x_parameter;
  chart.y_axis.label = y_parameter;
  for (std::size_t i = 0; i < xs.size(); ++i)
    chart.x_axis.ticks.emplace_back(static_cast<double>(i), formatValue("%g", xs[i]));
  for (std::size_t j = 0; j < ys.size(); ++j)
    chart.y_axis.ticks.emplace_back(static_cast<double>(j), formatValue("%g", ys[j]));
  chart.x_axis.range = std::make_pair(-0.5, static_cast<double>(xs.size()) - 0.5);
  chart.y_axis.range = std::make_pair(-0.5, static_cast<double>(ys.size()) - 0.5);
  chart.color_scale = viz::ColorScale{scale.axis().label + (scale.axis().ticks.empty() ? "" : " (log10)"), std::nullopt,
                                      viz::ColorMap::Viridis};
  chart.series.push_back(std::move(squares));
  viz::Figure figure;
  figure.title = "Sweep: " + method + " over two parameters";
  figure.subtitle = subtitle + " — cells without a result are left blank";
  figure.panels.push_back(std::move(chart));
  return figure;
}

std::vector<FigureJob> sweepFigureJobs(const std::vector<SweepCell>& cells, const std::string& subtitle) {
  std::vector<FigureJob> jobs;
  if (std::none_of(cells.begin(), cells.end(), [](const SweepCell& c) { return c.ok; })) return jobs;
  jobs.push_back({"box_plots.png",
                  "Each parameter set's ATE RMSE, drift and rate over its recordings: quartiles, "
                  "median, extremes and every cell.",
                  [cells, subtitle] { return sweepBoxFigure(cells, subtitle); }});
  std::set<std::string> parameters;
  for (const SweepCell& c : cells)
    for (const auto& [name, value] : c.parameters) parameters.insert(name);
  for (const std::string& parameter : parameters) {
    bool varied = false;
    for (const std::string& method : methodsOf(cells))
      varied = varied || valuesOf(cells, method, parameter).size() >= 2;
    if (!varied) continue;
    jobs.push_back({"sensitivity_" + parameter + ".png",
                    "The metrics against " + parameter + ": median and 10th to 90th percentile per method.",
                    [cells, parameter, subtitle] { return sweepSensitivityFigure(cells, parameter, subtitle); }});
  }
  for (const std::string& method : methodsOf(cells)) {
    std::vector<std::string> varied;
    for (const std::string& parameter : parameters)
      if (valuesOf(cells, method, parameter).size() >= 2) varied.push_back(parameter);
    if (varied.size() != 2) continue;
    jobs.push_back({"heat_map_" + method + ".png",
                    method + "'s median ATE RMSE over its grid of " + varied[0] + " and " + varied[1] + ".",
                    [cells, method, varied, subtitle] {
                      return sweepHeatMapFigure(cells, method, varied[0], varied[1], subtitle);
                    }});
  }
  return jobs;
}

}  // namespace lidarloc::plots
