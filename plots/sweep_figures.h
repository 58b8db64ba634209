#pragma once
// The figures of a sweep's summary (`lidarloc sweep`): box plots of each parameter set's
// ATE, drift and rate over its recordings, each parameter's sensitivity curves, and a
// heat map where a method varies two parameters. A metric whose values span more than
// kLogSpan (plots/value_axis.h) is drawn on a log axis, so that a diverged cell does not flatten the rest.
#include <map>
#include <string>
#include <vector>

#include "plots/figure_set.h"
#include "viz/figure.h"

namespace lidarloc::plots {

// One cell of a sweep as its figures see it.
struct SweepCell {
  std::string method;                        // the registration method
  std::string parameter_set;                 // "voxel_size=0.5", or "defaults"
  std::map<std::string, double> parameters;  // its numeric parameters
  bool ok = false;                           // finished with metrics
  double ate_rmse_m = 0;
  double drift_t_percent = 0;  // NaN where the drive is shorter than every segment
  double hz = 0;
};

// Box plots of ATE RMSE, KITTI translation drift (where any cell has one) and rate, a
// box per parameter set: the quartiles, the median, whiskers to the lowest and highest
// value, and every cell's value as a dot.
viz::Figure sweepBoxFigure(const std::vector<SweepCell>& cells, const std::string& subtitle);
// The metrics against one parameter's value: per method that varies it, the median over
// every other input (recordings, seeds, other parameters) and the 10th to 90th
// percentile band (dashed).
viz::Figure sweepSensitivityFigure(const std::vector<SweepCell>& cells, const std::string& parameter,
                                   const std::string& subtitle);
// One method's median ATE RMSE over a grid of two parameters, a coloured square per pair.
viz::Figure sweepHeatMapFigure(const std::vector<SweepCell>& cells, const std::string& method,
                               const std::string& x_parameter, const std::string& y_parameter,
                               const std::string& subtitle);

// Every sweep figure that the cells give: the box plots, a sensitivity figure per
// parameter with two or more values, a heat map per method with a two-parameter grid.
std::vector<FigureJob> sweepFigureJobs(const std::vector<SweepCell>& cells, const std::string& subtitle);

}  // namespace lidarloc::plots
