#pragma once
// frames.csv of a `lidarloc run` method folder: one row per frame with the
// registration report. The one writer and the one reader, with one set of rules, for
// the runner, the evaluation and the viewer.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lidarloc::results {

struct FrameRow {
  std::size_t frame_index = 0;
  std::int64_t frame_id = 0;
  double timestamp = 0;
  double fitness = 0;
  double inlier_ratio = 0;
  int iterations = 0;
  bool converged = false;
  std::size_t points_in = 0;
  std::size_t points_used = 0;
  double time_ms = 0;  // estimate() + commit()
  std::string start;   // where the accepted alignment started (FrameRegistration::start); may be empty
  bool flagged = false;
  std::string reason;  // why the frame was flagged; empty when it was not
};

// The columns, in the order lidarloc writes them.
inline constexpr std::array<const char*, 13> kFrameColumns = {
    "frame_index", "frame_id",    "timestamp", "fitness", "inlier_ratio", "iterations", "converged",
    "points_in",   "points_used", "time_ms",   "start",   "flagged",      "reason"};

std::string formatFramesCsv(const std::vector<FrameRow>& rows);

// A frames.csv as read: the rows, and which columns the file had (found by name, in
// any order; only frame_id is required, the others keep FrameRow's defaults when
// absent: converged = true and flagged = false then). Every row has exactly as many
// fields as the header; numbers must be numbers, flags 0 or 1, frame_index (when
// present) 0, 1, 2, ... Throws InputError naming the file and line.
struct FramesTable {
  std::vector<FrameRow> rows;
  std::vector<std::string> columns;
  bool has(const std::string& column) const;
};
FramesTable readFramesCsv(const std::filesystem::path& file);

}  // namespace lidarloc::results
