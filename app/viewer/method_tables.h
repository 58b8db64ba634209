#pragma once
// The viewer's tables with one column per method: this frame's registration report and
// the metrics. Any number of methods fit: the tables scroll sideways, row heads fixed.
#include <cstddef>
#include <vector>

#include "app/viewer/metrics_table.h"
#include "app/viewer/run_data.h"

namespace lidarloc::viewer {

void frameReportTable(const std::vector<MethodResults>& methods, std::size_t frame);
// The best value of each row in green.
void metricsTableView(const MetricsTable& table);

}  // namespace lidarloc::viewer
