#include "app/viewer/metrics_table.h"

#include <algorithm>
#include <cstdio>

namespace lidarloc::viewer {
namespace {

std::string number(const nlohmann::json& j, const char* format) {
  if (!j.is_number()) return "-";
  char text[32];
  std::snprintf(text, sizeof text, format, j.get<double>());
  return text;
}

// The value at a JSON pointer, or null.
nlohmann::json at(const nlohmann::json& j, const char* pointer) {
  const nlohmann::json::json_pointer p(pointer);
  return j.contains(p) ? j[p] : nlohmann::json();
}

enum class Best { Lowest, Highest, None };
struct Row {
  const char* label;
  const char* pointer;  // into one method's entry of metrics.json
  const char* format;
  Best best = Best::Lowest;
};

// The evaluation's headline numbers, as in the thesis' table and `lidarloc eval`.
constexpr Row kEvaluationRows[] = {
    {"ATE RMSE [m]", "/ate/translation_m/rmse", "%.3f"},
    {"ATE max [m]", "/ate/translation_m/max", "%.3f"},
    {"ATE rot. RMSE [deg]", "/ate/rotation_deg/rmse", "%.3f"},
    {"RPE RMSE [m]", "/rpe/translation_m/rmse", "%.4f"},
    {"RPE rot. RMSE [deg]", "/rpe/rotation_deg/rmse", "%.4f"},
    {"drift [%]", "/kitti_drift/translation_error_percent", "%.2f"},
    {"drift [deg/100 m]", "/kitti_drift/rotation_error_deg_per_100m", "%.3f"},
    {"AM x [m]", "/thesis/x/am_m", "%.3f"},
    {"AM y [m]", "/thesis/y/am_m", "%.3f"},
    {"AM z [m]", "/thesis/z/am_m", "%.3f"},
    {"AM yaw [rad]", "/thesis/yaw/am_rad", "%.4f"},
    {"Hz", "/run/hz", "%.1f", Best::Highest},
    {"median time [ms]", "/run/median_ms", "%.1f"},
    {"flagged frames", "/run/flagged_frames", "%.0f"},
};

// What a run alone says (no ground truth to evaluate against).
constexpr Row kRunRows[] = {
    {"frames", "/totals/frames", "%.0f", Best::None},  {"Hz", "/totals/hz", "%.1f", Best::Highest},
    {"median time [ms]", "/totals/median_ms", "%.1f"}, {"mean time [ms]", "/totals/mean_ms", "%.1f"},
    {"failures", "/totals/failures", "%.0f"},
};

// The columns whose printed value is the row's best (equal printed values all count).
std::vector<std::size_t> bestColumns(const std::vector<std::string>& cells, Best best) {
  std::vector<std::pair<double, std::size_t>> values;
  for (std::size_t c = 0; c < cells.size(); ++c)
    if (cells[c] != "-") values.emplace_back(std::stod(cells[c]), c);
  std::vector<std::size_t> columns;
  if (best == Best::None || values.size() < 2) return columns;
  const auto winner = best == Best::Lowest ? std::min_element(values.begin(), values.end())
                                           : std::max_element(values.begin(), values.end());
  for (const auto& [value, column] : values)
    if (cells[column] == cells[winner->second]) columns.push_back(column);
  return columns;
}

void addRow(MetricsTable& table, const std::string& label, std::vector<std::string> cells, Best best) {
  table.rows.push_back(label);
  table.best.push_back(bestColumns(cells, best));
  table.cells.push_back(std::move(cells));
}

}  // namespace

MetricsTable metricsTable(const ViewerData& data) {
  MetricsTable table;
  for (const MethodResults& m : data.methods) table.methods.push_back(m.name);
  const bool evaluated = data.metrics.is_object() && data.metrics.contains("methods");
  if (evaluated) {
    table.source = data.metrics_source;
    for (const Row& row : kEvaluationRows) {
      std::vector<std::string> cells;
      for (const MethodResults& run : data.methods) {
        const auto& entries = data.metrics["methods"];
        const auto entry = std::find_if(entries.begin(), entries.end(),
                                        [&](const nlohmann::json& e) { return e.value("method", "") == run.name; });
        cells.push_back(entry == entries.end() ? "-" : number(at(*entry, row.pointer), row.format));
      }
      addRow(table, row.label, std::move(cells), row.best);
    }
    return table;
  }
  table.source = data.evaluation_error.empty()
                     ? "from run.json and frames.csv (no ground truth to evaluate against)"
                     : "from run.json and frames.csv (evaluation failed: " + data.evaluation_error + ")";
  for (const Row& row : kRunRows) {
    std::vector<std::string> cells;
    for (const MethodResults& run : data.methods)
      cells.push_back(run.run_info.is_object() ? number(at(run.run_info, row.pointer), row.format) : "-");
    addRow(table, row.label, std::move(cells), row.best);
  }
  std::vector<std::string> flagged;
  for (const MethodResults& run : data.methods)
    flagged.push_back(run.reports.empty()
                          ? "-"
                          : std::to_string(std::count_if(run.reports.begin(), run.reports.end(),
                                                         [](const FrameReport& r) { return r.flagged; })));
  addRow(table, "flagged frames", std::move(flagged), Best::Lowest);
  return table;
}

}  // namespace lidarloc::viewer
