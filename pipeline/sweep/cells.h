#pragma once
// A sweep's cells on disk: their identity (the folder's name), what each recorded when
// it finished, and the summary tables over all of them. See docs/sweep.md.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/sweep/plan.h"

namespace lidarloc::sweep {

// What a recording is, for the cells' identity: a simulated drive's options, or a
// path's real path and the relative name, size and modification time of every file in
// it (a file: its own). InputError when the path does not exist.
nlohmann::json recordingIdentity(const PlanRecording& recording);
// 16 hex digits: the FNV-1a hash of the value's compact JSON (keys sorted).
std::string hashOf(const nlohmann::json& value);
// Everything a cell's result depends on: the recording's identity, the method and its
// parameters, the eval options and lidarloc's version.
nlohmann::json cellInputs(const Plan& plan, const Cell& cell, const nlohmann::json& recording_identity);

// The metrics a cell reports, from its eval's metrics.json (one method in it).
struct CellMetrics {
  double ate_rmse_m = 0;
  double rpe_rmse_m = 0;
  double drift_t_percent = 0;       // NaN where the drive is shorter than every segment
  double drift_r_deg_per_100m = 0;  // likewise
  double hz = 0;                    // frames registered per second
  std::size_t flagged_frames = 0;
};
CellMetrics readCellMetrics(const std::filesystem::path& metrics_json);

// What a finished cell wrote (cell.json): its inputs, and its metrics or its error.
struct CellRecord {
  std::string id;
  nlohmann::json inputs;
  bool ok = false;
  std::string error;
  CellMetrics metrics;
  double seconds = 0;  // wall time of its commands
};
nlohmann::json toJson(const CellRecord& record);
CellRecord cellRecordFromJson(const nlohmann::json& doc, const std::filesystem::path& file);

// A row of the summary: a cell of the plan, finished or not.
struct SummaryRow {
  const PlanRecording* recording;
  const PlanMethod* method;
  std::string id;
  std::optional<CellRecord> record;  // none: not run (or killed before it finished)
};
// A figure of the summary, in its figures/ folder.
struct SummaryFigure {
  std::string file;
  std::string caption;
};
// Writes cells.csv, table.csv, table.md and table.tex into `folder` (which exists):
// one row per cell, and per method and parameter set the mean ± std, median and worst
// of each metric over the recordings, the best in bold; and index.html: the counts,
// that table, the figures (figures_note says why there are none) and every cell, linked
// to its own files in ../cells/.
void writeSummaryTables(const std::filesystem::path& folder, const Plan& plan, const std::vector<SummaryRow>& rows,
                        const std::vector<SummaryFigure>& figures = {}, const std::string& figures_note = {});

}  // namespace lidarloc::sweep
