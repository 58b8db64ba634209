#include "pipeline/results/frames_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "pipeline/common/inputs.h"
#include "pipeline/common/error.h"

namespace lidarloc::results {
namespace fs = std::filesystem;
namespace {

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> fields(1);
  for (char c : line) {
    if (c == ',')
      fields.emplace_back();
    else
      fields.back() += c;
  }
  if (!fields.back().empty() && fields.back().back() == '\r') fields.back().pop_back();
  return fields;
}

}  // namespace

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
    text += line + r.start + (r.flagged ? ",1," : ",0,") + r.reason + "\n";
  }
  return text;
}

FramesTable readFramesCsv(const fs::path& file) {
  std::istringstream in(readTextFile(file, kTableTextBytes, "frames.csv"));
  std::string line;
  if (!std::getline(in, line)) throw InputError(file, "empty: expected a header line");
  FramesTable table;
  table.columns = splitCsv(line);
  auto column = [&](const char* name) -> std::optional<std::size_t> {
    const auto it = std::find(table.columns.begin(), table.columns.end(), name);
    if (it == table.columns.end()) return std::nullopt;
    return static_cast<std::size_t>(it - table.columns.begin());
  };
  if (!column("frame_id")) throw InputError(file, 1, "no frame_id column in the header");

  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> fields = splitCsv(line);
    if (fields.size() != table.columns.size())
      throw InputError(file, line_no,
                       "expected " + std::to_string(table.columns.size()) + " fields as in the header, got " +
                           std::to_string(fields.size()));
    auto number = [&](const char* name, double fallback) {
      const auto col = column(name);
      if (!col) return fallback;
      const std::string& text = fields[*col];
      double v = 0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(v))
        throw InputError(file, line_no, std::string(name) + " is not a number: '" + text.substr(0, 40) + "'");
      return v;
    };
    auto count = [&](const char* name) {
      const double v = number(name, 0);
      if (v < 0 || v != std::floor(v) || v > 9e15)
        throw InputError(file, line_no, std::string(name) + " is not a count: '" + fields[*column(name)] + "'");
      return static_cast<std::size_t>(v);
    };
    auto flag = [&](const char* name, bool fallback) {
      const auto col = column(name);
      if (!col) return fallback;
      if (fields[*col] != "0" && fields[*col] != "1")
        throw InputError(file, line_no,
                         std::string(name) + " must be 0 or 1, got '" + fields[*col].substr(0, 40) + "'");
      return fields[*col] == "1";
    };
    FrameRow r;
    const double id = number("frame_id", 0);
    if (id != std::floor(id) || std::abs(id) > 9e15)
      throw InputError(file, line_no, "frame_id is not an integer: '" + fields[*column("frame_id")] + "'");
    r.frame_id = static_cast<std::int64_t>(id);
    r.frame_index = column("frame_index") ? count("frame_index") : table.rows.size();
    if (r.frame_index != table.rows.size())
      throw InputError(file, line_no,
                       "frame_index " + std::to_string(r.frame_index) + " out of order (expected " +
                           std::to_string(table.rows.size()) + ")");
    r.timestamp = number("timestamp", 0);
    r.fitness = number("fitness", 0);
    r.inlier_ratio = number("inlier_ratio", 0);
    r.iterations = static_cast<int>(std::min<std::size_t>(count("iterations"), 1u << 30));
    r.converged = flag("converged", true);
    r.points_in = count("points_in");
    r.points_used = count("points_used");
    r.time_ms = number("time_ms", 0);
    if (const auto col = column("start")) r.start = fields[*col];
    r.flagged = flag("flagged", false);
    if (const auto col = column("reason")) r.reason = fields[*col];
    table.rows.push_back(std::move(r));
  }
  if (table.rows.empty()) throw InputError(file, "no frames (only a header)");
  return table;
}

}  // namespace lidarloc::results
