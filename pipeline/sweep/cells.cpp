#include "pipeline/sweep/cells.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include "lidarloc/version.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/text_lines.h"

namespace lidarloc::sweep {
using nlohmann::json;
namespace fs = std::filesystem;
namespace {

json fileIdentity(const fs::path& file, const std::string& name) {
  const auto modified = fs::last_write_time(file).time_since_epoch();
  return {{"name", name},
          {"size", fs::file_size(file)},
          {"modified_ns", std::chrono::duration_cast<std::chrono::nanoseconds>(modified).count()}};
}

double numberOr(const json& object, const char* key, double otherwise) {
  const auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<double>() : otherwise;
}

// The metrics of the tables, each with its heading, its unit and which way is better.
struct MetricColumn {
  const char* key;
  const char* heading;
  bool higher_is_better;
  double CellMetrics::*member;
};
const MetricColumn kMetricColumns[] = {
    {"ate_rmse_m", "ATE RMSE [m]", false, &CellMetrics::ate_rmse_m},
    {"rpe_rmse_m", "RPE RMSE [m]", false, &CellMetrics::rpe_rmse_m},
    {"drift_t_percent", "drift t [%]", false, &CellMetrics::drift_t_percent},
    {"drift_r_deg_per_100m", "drift r [deg/100 m]", false, &CellMetrics::drift_r_deg_per_100m},
    {"hz", "Hz", true, &CellMetrics::hz},
};

struct Statistics {
  std::size_t count = 0;
  double mean = std::nan(""), std = std::nan(""), median = std::nan(""), worst = std::nan("");
};

Statistics statisticsOf(std::vector<double> values, bool higher_is_better) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  Statistics s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(values.size());
  double squares = 0;
  for (double v : values) squares += (v - s.mean) * (v - s.mean);
  s.std = values.size() > 1 ? std::sqrt(squares / static_cast<double>(values.size() - 1)) : 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  s.median = n % 2 ? values[n / 2] : (values[n / 2 - 1] + values[n / 2]) / 2;
  s.worst = higher_is_better ? values.front() : values.back();
  return s;
}

std::string number(double v) {
  if (!std::isfinite(v)) return "";
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

std::string texEscaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '_' || c == '&' || c == '%' || c == '#' || c == '$' || c == '{' || c == '}') out += '\\';
    out += c;
  }
  return out;
}

std::string parametersText(const json& parameters) {
  std::string text;
  for (const auto& [name, value] : parameters.items())
    text += (text.empty() ? "" : " ") + name + "=" + valueText(value);
  return text.empty() ? "defaults" : text;
}

}  // namespace

json recordingIdentity(const PlanRecording& recording) {
  if (recording.simulate.is_object()) return {{"simulate", recording.simulate}};
  std::error_code ec;
  const fs::path real = fs::canonical(recording.path, ec);
  if (ec) throw InputError(recording.path, "does not exist (a recording of the plan)");
  json files = json::array();
  if (fs::is_directory(real)) {
    std::vector<fs::path> paths;
    for (const auto& entry : fs::recursive_directory_iterator(real))
      if (entry.is_regular_file()) paths.push_back(entry.path());
    std::sort(paths.begin(), paths.end());
    for (const fs::path& p : paths) files.push_back(fileIdentity(p, p.lexically_relative(real).string()));
  } else {
    files.push_back(fileIdentity(real, real.filename().string()));
  }
  return {{"path", real.string()}, {"files", files}};
}

std::string hashOf(const json& value) {
  std::uint64_t hash = 14695981039346656037ull;
  for (unsigned char c : value.dump()) hash = (hash ^ c) * 1099511628211ull;
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

json cellInputs(const Plan& plan, const Cell& cell, const json& recording_identity) {
  const PlanMethod& method = plan.methods[cell.method];
  return {{"recording", recording_identity},
          {"method", method.name},
          {"parameters", method.parameters},
          {"eval", {{"align", plan.eval.align}, {"segments", plan.eval.segments}}},
          {"lidarloc_version", kVersion}};
}

CellMetrics readCellMetrics(const fs::path& metrics_json) {
  const json doc = readJsonFile(metrics_json);
  if (!doc.contains("methods") || !doc["methods"].is_array() || doc["methods"].size() != 1)
    throw InputError(metrics_json, "expected the metrics of one method");
  const json& m = doc["methods"][0];
  CellMetrics c;
  const double nan = std::nan("");
  c.ate_rmse_m = numberOr(m.value("ate", json::object()).value("translation_m", json::object()), "rmse", nan);
  c.rpe_rmse_m = numberOr(m.value("rpe", json::object()).value("translation_m", json::object()), "rmse", nan);
  const json drift = m.value("kitti_drift", json::object());
  const bool has_drift = drift.value("available", false);
  c.drift_t_percent = has_drift ? numberOr(drift, "translation_error_percent", nan) : nan;
  c.drift_r_deg_per_100m = has_drift ? numberOr(drift, "rotation_error_deg_per_100m", nan) : nan;
  const json run = m.value("run", json::object());
  c.hz = numberOr(run, "hz", nan);
  c.flagged_frames = static_cast<std::size_t>(numberOr(run, "flagged_frames", 0));
  return c;
}

json toJson(const CellRecord& r) {
  json metrics = json::object();
  for (const MetricColumn& column : kMetricColumns) {
    const double v = r.metrics.*column.member;
    metrics[column.key] = std::isfinite(v) ? json(v) : json(nullptr);
  }
  metrics["flagged_frames"] = r.metrics.flagged_frames;
  return {{"id", r.id},       {"inputs", r.inputs}, {"status", r.ok ? "ok" : "failed"},
          {"error", r.error}, {"metrics", metrics}, {"seconds", r.seconds}};
}

CellRecord cellRecordFromJson(const json& doc, const fs::path& file) {
  if (!doc.is_object() || !doc.contains("status") || !doc.contains("inputs") || !doc.contains("id"))
    throw InputError(file, "not a sweep cell's record (status, inputs and id expected)");
  CellRecord r;
  r.id = doc["id"].get<std::string>();
  r.inputs = doc["inputs"];
  r.ok = doc["status"] == "ok";
  r.error = doc.value("error", "");
  r.seconds = numberOr(doc, "seconds", 0);
  const json metrics = doc.value("metrics", json::object());
  for (const MetricColumn& column : kMetricColumns)
    r.metrics.*column.member = numberOr(metrics, column.key, std::nan(""));
  r.metrics.flagged_frames = static_cast<std::size_t>(numberOr(metrics, "flagged_frames", 0));
  return r;
}

namespace {

// cells.csv: one row per cell.
std::string cellsCsv(const Plan& plan, const std::vector<SummaryRow>& rows) {
  std::ostringstream cells;
  cells << "cell,recording,seed,method";
  for (const std::string& name : plan.parameter_names) cells << "," << csvField(name);
  cells << ",status,error";
  for (const MetricColumn& column : kMetricColumns) cells << "," << column.key;
  cells << ",flagged_frames,seconds\n";
  for (const SummaryRow& row : rows) {
    cells << row.id << "," << csvField(row.recording->label) << "," << row.recording->seed << ","
          << csvField(row.method->name);
    for (const std::string& name : plan.parameter_names)
      cells << "," << (row.method->parameters.contains(name) ? csvField(valueText(row.method->parameters[name])) : "");
    const std::string status = !row.record ? "pending" : row.record->ok ? "ok" : "failed";
    cells << "," << status << "," << csvField(row.record ? row.record->error : "");
    for (const MetricColumn& column : kMetricColumns)
      cells << "," << (row.record && row.record->ok ? number(row.record->metrics.*column.member) : "");
    cells << "," << (row.record && row.record->ok ? std::to_string(row.record->metrics.flagged_frames) : "") << ","
          << (row.record ? number(row.record->seconds) : "") << "\n";
  }
  return cells.str();
}

// A method and parameter set over its recordings: one Statistics per kMetricColumns.
struct Group {
  const PlanMethod* method;
  std::size_t cells = 0, ok = 0;
  std::vector<Statistics> statistics;
};

std::vector<Group> groupsOf(const Plan& plan, const std::vector<SummaryRow>& rows) {
  std::vector<Group> groups;
  for (const PlanMethod& method : plan.methods) {
    Group g{&method, 0, 0, {}};
    for (const MetricColumn& column : kMetricColumns) {
      std::vector<double> values;
      for (const SummaryRow& row : rows)
        if (row.method == &method && row.record && row.record->ok) values.push_back(row.record->metrics.*column.member);
      g.statistics.push_back(statisticsOf(values, column.higher_is_better));
    }
    for (const SummaryRow& row : rows)
      if (row.method == &method) g.cells += 1, g.ok += row.record && row.record->ok;
    groups.push_back(std::move(g));
  }
  return groups;
}

// Per metric, the group with the best mean (groups.size() where none has one).
std::vector<std::size_t> bestGroups(const std::vector<Group>& groups) {
  const std::size_t metric_count = std::size(kMetricColumns);
  std::vector<std::size_t> best(metric_count, groups.size());
  for (std::size_t k = 0; k < metric_count; ++k)
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const double mean = groups[g].statistics[k].mean;
      if (!std::isfinite(mean)) continue;
      const bool better =
          best[k] == groups.size() || (kMetricColumns[k].higher_is_better ? mean > groups[best[k]].statistics[k].mean
                                                                          : mean < groups[best[k]].statistics[k].mean);
      if (better) best[k] = g;
    }
  return best;
}

// table.csv, table.md and table.tex of the groups, the best of each column in bold;
// returns the same table in HTML, for index.html.
std::string writeGroupTables(const fs::path& folder, const std::vector<Group>& groups) {
  const std::vector<std::size_t> best = bestGroups(groups);
  const std::size_t metric_count = std::size(kMetricColumns);
  std::ostringstream csv, md, tex, html;
  html << "<table>\n<tr><th>method</th><th>parameters</th><th>ok</th>";
  csv << "method,parameters,cells,ok";
  md << "| method | parameters | ok |";
  std::string md_rule = "|---|---|---:|";
  tex << "\\begin{tabular}{llr";
  for (std::size_t k = 0; k < metric_count; ++k) tex << "r";
  tex << "}\n\\toprule\nmethod & parameters & ok";
  for (const MetricColumn& column : kMetricColumns) {
    for (const char* stat : {"mean", "std", "median", "worst"}) csv << "," << column.key << "_" << stat;
    md << " " << column.heading << " |";
    md_rule += "---:|";
    tex << " & " << texEscaped(column.heading);
    html << "<th>" << htmlEscaped(column.heading) << "</th>";
  }
  html << "</tr>\n";
  csv << "\n";
  md << "\n" << md_rule << "\n";
  tex << " \\\\\n\\midrule\n";
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const Group& group = groups[g];
    const std::string parameters = parametersText(group.method->parameters);
    const std::string ok = std::to_string(group.ok) + "/" + std::to_string(group.cells);
    csv << csvField(group.method->name) << "," << csvField(parameters) << "," << group.cells << "," << group.ok;
    md << "| " << group.method->name << " | " << parameters << " | " << ok << " |";
    tex << texEscaped(group.method->name) << " & " << texEscaped(parameters) << " & " << ok;
    html << "<tr><td>" << htmlEscaped(group.method->name) << "</td><td>" << htmlEscaped(parameters) << "</td><td>" << ok
         << "</td>";
    for (std::size_t k = 0; k < metric_count; ++k) {
      const Statistics& s = group.statistics[k];
      csv << "," << number(s.mean) << "," << number(s.std) << "," << number(s.median) << "," << number(s.worst);
      const bool bold = best[k] == g;
      const std::string summary = s.count ? number(s.mean) + " ± " + number(s.std) + " (median " + number(s.median) +
                                                ", worst " + number(s.worst) + ")"
                                          : "–";
      md << " " << (bold ? "**" + summary + "**" : summary) << " |";
      const std::string cell = s.count ? "$" + number(s.mean) + " \\pm " + number(s.std) + "$" : "--";
      tex << " & " << (bold ? "\\textbf{" + cell + "}" : cell);
      html << "<td>" << (bold ? "<b>" + htmlEscaped(summary) + "</b>" : htmlEscaped(summary)) << "</td>";
    }
    html << "</tr>\n";
    csv << "\n";
    md << "\n";
    tex << " \\\\\n";
  }
  tex << "\\bottomrule\n\\end{tabular}\n";
  md << "\nMean ± standard deviation (median, worst) over the recordings and seeds of each row; the best mean of "
        "each column in bold.\n";
  writeFileAtomically(folder / "table.csv", csv.str());
  writeFileAtomically(folder / "table.md", md.str());
  writeFileAtomically(folder / "table.tex", tex.str());
  html << "</table>\n";
  return html.str();
}

// index.html: the counts, the group table, the figures and every cell with links to its
// own files (the summary folder sits beside cells/).
std::string summaryIndex(const fs::path& cells_dir, const Plan& plan, const std::vector<SummaryRow>& rows,
                         const std::string& group_table, const std::vector<SummaryFigure>& figures,
                         const std::string& figures_note) {
  std::size_t ok = 0, failed = 0;
  for (const SummaryRow& row : rows)
    if (row.record) (row.record->ok ? ok : failed)++;
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>lidarloc sweep</title>\n<style>"
          "body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;margin:1em 0}"
          "td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;font-size:14px}img{max-width:100%}"
          ".failed{color:#a00}</style></head><body>\n<h1>lidarloc sweep</h1>\n<p>"
       << rows.size() << " cells: " << ok << " ok, " << failed << " failed, " << rows.size() - ok - failed
       << " not run. Tables: <a href=\"cells.csv\">cells.csv</a>, <a href=\"table.csv\">table.csv</a>, <a "
          "href=\"table.md\">table.md</a>, <a href=\"table.tex\">table.tex</a>.</p>\n<h2>Per method and parameter "
          "set</h2>\n"
       << group_table
       << "<p>Mean ± standard deviation (median, worst) over the recordings and seeds of each row; the best mean of "
          "each column in bold.</p>\n<h2>Figures</h2>\n";
  if (!figures_note.empty()) html << "<p>" << htmlEscaped(figures_note) << "</p>\n";
  for (const SummaryFigure& f : figures)
    html << "<figure><img src=\"figures/" << htmlEscaped(f.file) << "\" alt=\"" << htmlEscaped(f.file)
         << "\"><figcaption>" << htmlEscaped(f.caption) << "</figcaption></figure>\n";
  html << "<h2>Cells</h2>\n<table>\n<tr><th>cell</th><th>recording</th><th>method</th><th>parameters</th>"
          "<th>status</th><th>ATE RMSE [m]</th><th>error</th></tr>\n";
  for (const SummaryRow& row : rows) {
    const std::string cell = "../cells/" + row.id + "/";
    html << "<tr><td>";
    if (row.record) {
      html << "<a href=\"" << cell << "cell.json\">" << row.id << "</a>";
      if (row.record->ok) html << " <a href=\"" << cell << "eval/metrics.md\">metrics</a>";
      if (fs::exists(cells_dir / row.id / "log.txt")) html << " <a href=\"" << cell << "log.txt\">log</a>";
    } else {
      html << row.id;
    }
    const std::string status = !row.record ? "not run" : row.record->ok ? "ok" : "failed";
    html << "</td><td>" << htmlEscaped(row.recording->label) << "</td><td>" << htmlEscaped(row.method->name)
         << "</td><td>" << htmlEscaped(parametersText(row.method->parameters)) << "</td><td"
         << (status == "failed" ? " class=\"failed\"" : "") << ">" << status << "</td><td>"
         << (row.record && row.record->ok ? number(row.record->metrics.ate_rmse_m) : "") << "</td><td>"
         << htmlEscaped(row.record ? row.record->error : "") << "</td></tr>\n";
  }
  html << "</table>\n<p>Plan: " << plan.recordings.size() << " recordings, " << plan.methods.size()
       << " parameter sets, eval --align " << htmlEscaped(plan.eval.align) << ".</p>\n</body></html>\n";
  return html.str();
}

}  // namespace

void writeSummaryTables(const fs::path& folder, const Plan& plan, const std::vector<SummaryRow>& rows,
                        const std::vector<SummaryFigure>& figures, const std::string& figures_note) {
  writeFileAtomically(folder / "cells.csv", cellsCsv(plan, rows));
  const std::string group_table = writeGroupTables(folder, groupsOf(plan, rows));
  writeFileAtomically(folder / "index.html",
                      summaryIndex(folder.parent_path() / "cells", plan, rows, group_table, figures, figures_note));
}

}  // namespace lidarloc::sweep
