#include "pipeline/results/loops_csv.h"

#include <cstdio>

#include "pipeline/common/text_lines.h"
#include "pipeline/results/csv_table.h"

namespace lidarloc::results {

std::string formatLoopsCsv(const std::vector<LoopRow>& rows) {
  std::string csv;
  for (const char* column : kLoopColumns) csv += std::string(csv.empty() ? "" : ",") + column;
  csv += "\n";
  for (const LoopRow& r : rows) {
    char line[320];
    std::snprintf(line, sizeof line, "%zu,%zu,%.2f,%.3f,%.4f,%.4f,%.4f,%.4f,%d,", r.query_frame, r.match_frame,
                  r.travel, r.odometry_gap, r.descriptor_distance, r.inlier_ratio, r.constraint,
                  r.runner_up_inlier_ratio, r.accepted ? 1 : 0);
    csv += line;
    csv += csvField(r.verdict);
    std::snprintf(line, sizeof line, ",%.4f,%.4f,%.4f,%.4f\n", r.x, r.y, r.z, r.yaw_deg);
    csv += line;
  }
  return csv;
}

std::vector<LoopRow> readLoopsCsv(const std::filesystem::path& file) {
  const CsvTable csv(file, "loops.csv");
  for (const char* column : {"query_frame", "match_frame", "accepted"}) csv.require(column);
  std::vector<LoopRow> rows;
  for (std::size_t i = 0; i < csv.rows(); ++i) {
    LoopRow r;
    r.query_frame = csv.count(i, "query_frame");
    r.match_frame = csv.count(i, "match_frame");
    r.travel = csv.number(i, "travel_m", 0);
    r.odometry_gap = csv.number(i, "odometry_gap_m", 0);
    r.descriptor_distance = csv.number(i, "descriptor_distance", 0);
    r.inlier_ratio = csv.number(i, "inlier_ratio", 0);
    r.constraint = csv.number(i, "constraint", 0);
    r.runner_up_inlier_ratio = csv.number(i, "runner_up_inlier_ratio", -1);
    r.accepted = csv.flag(i, "accepted", false);
    r.verdict = csv.text(i, "verdict");
    r.x = csv.number(i, "x", 0);
    r.y = csv.number(i, "y", 0);
    r.z = csv.number(i, "z", 0);
    r.yaw_deg = csv.number(i, "yaw_deg", 0);
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace lidarloc::results
