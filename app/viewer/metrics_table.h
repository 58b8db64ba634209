#pragma once
// The viewer's metrics table: rows of metrics, one column per method, as text. Taken
// from the evaluation (metrics.json of `lidarloc eval`, or computed by the viewer),
// else from what `lidarloc run` recorded (run.json, frames.csv).
#include <string>
#include <vector>

#include "app/viewer/run_data.h"

namespace lidarloc::viewer {

struct MetricsTable {
  std::string source;                           // where the numbers come from
  std::vector<std::string> methods;             // column heads
  std::vector<std::string> rows;                // row heads, with units
  std::vector<std::vector<std::string>> cells;  // [row][method], "-" where unknown
  // [row]: the columns holding the row's best value (lowest error, highest rate), empty
  // where fewer than two methods have a value or the row has no best (counts).
  std::vector<std::vector<std::size_t>> best;
};

MetricsTable metricsTable(const ViewerData& data);

}  // namespace lidarloc::viewer
