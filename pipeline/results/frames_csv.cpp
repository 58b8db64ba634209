#include "pipeline/results/frames_csv.h"

#include <algorithm>
#include <cstdio>

#include "pipeline/common/error.h"
#include "pipeline/common/text_lines.h"
#include "pipeline/results/csv_table.h"

namespace lidarloc::results {
namespace fs = std::filesystem;

bool FramesTable::has(const std::string& column) const {
  return std::find(columns.begin(), columns.end(), column) != columns.end();
}

std::string formatFramesCsv(const std::vector<FrameRow>& rows) {
  std::string text;
  for (const char* column : kFrameColumns) text += std::string(text.empty() ? "" : ",") + column;
  text += "\n";
  char line[512];
  for (const FrameRow& r : rows) {
    std::snprintf(line, sizeof line, "%zu,%lld,%.6f,%.9g,%.6f,%d,%d,%zu,%zu,%.3f,", r.frame_index,
                  static_cast<long long>(r.frame_id), r.timestamp, r.fitness, r.inlier_ratio, r.iterations,
                  r.converged ? 1 : 0, r.points_in, r.points_used, r.time_ms);
    text += line + csvField(r.start) + (r.flagged ? ",1," : ",0,") + csvField(r.reason) + "\n";
  }
  return text;
}

FramesTable readFramesCsv(const fs::path& file) {
  const CsvTable csv(file, "frames.csv");
  csv.require("frame_id");
  FramesTable table;
  table.columns = csv.columns();
  for (std::size_t i = 0; i < csv.rows(); ++i) {
    FrameRow r;
    r.frame_id = csv.integer(i, "frame_id");
    r.frame_index = csv.has("frame_index") ? csv.count(i, "frame_index") : i;
    if (r.frame_index != i)
      csv.fail(i,
               "frame_index " + std::to_string(r.frame_index) + " out of order (expected " + std::to_string(i) + ")");
    r.timestamp = csv.number(i, "timestamp", 0);
    r.fitness = csv.number(i, "fitness", 0);
    r.inlier_ratio = csv.number(i, "inlier_ratio", 0);
    r.iterations = static_cast<int>(std::min<std::size_t>(csv.count(i, "iterations"), 1u << 30));
    r.converged = csv.flag(i, "converged", true);
    r.points_in = csv.count(i, "points_in");
    r.points_used = csv.count(i, "points_used");
    r.time_ms = csv.number(i, "time_ms", 0);
    r.start = csv.text(i, "start");
    r.flagged = csv.flag(i, "flagged", false);
    r.reason = csv.text(i, "reason");
    table.rows.push_back(std::move(r));
  }
  if (table.rows.empty()) throw InputError(file, "no frames (only a header)");
  return table;
}

}  // namespace lidarloc::results
