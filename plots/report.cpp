#include "plots/report.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/text_lines.h"
#include "pipeline/evaluation/metrics.h"
#include "pipeline/evaluation/report.h"

namespace lidarloc::plots {
namespace fs = std::filesystem;
namespace {

// **bold**, `code` and [text](link) within a line; the rest escaped.
std::string inlineHtml(const std::string& text) {
  std::string out;
  bool bold = false;
  for (std::size_t i = 0; i < text.size();) {
    if (text.compare(i, 2, "**") == 0) {
      out += bold ? "</strong>" : "<strong>";
      bold = !bold;
      i += 2;
    } else if (text[i] == '`') {
      const std::size_t end = text.find('`', i + 1);
      if (end == std::string::npos) {
        out += htmlEscaped(text.substr(i));
        break;
      }
      out += "<code>" + htmlEscaped(text.substr(i + 1, end - i - 1)) + "</code>";
      i = end + 1;
    } else if (text[i] == '[') {
      const std::size_t close = text.find("](", i);
      const std::size_t end = close == std::string::npos ? close : text.find(')', close);
      if (end == std::string::npos) {
        out += "[";
        ++i;
        continue;
      }
      out += "<a href=\"" + htmlEscaped(text.substr(close + 2, end - close - 2)) + "\">" +
             inlineHtml(text.substr(i + 1, close - i - 1)) + "</a>";
      i = end + 1;
    } else {
      out += htmlEscaped(std::string(1, text[i]));
      ++i;
    }
  }
  if (bold) out += "</strong>";
  return out;
}

std::vector<std::string> tableCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string s = line;
  if (!s.empty() && s.front() == '|') s.erase(0, 1);
  if (!s.empty() && s.back() == '|') s.pop_back();
  std::stringstream in(s);
  std::string cell;
  while (std::getline(in, cell, '|')) {
    const auto a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
    cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
  }
  return cells;
}

bool isTableSeparator(const std::string& line) {
  return line.size() > 2 && line[0] == '|' && line.find_first_not_of("|-: ") == std::string::npos;
}

std::string markdownToHtmlWith(const std::string& markdown, const std::map<std::string, std::string>& images) {
  std::vector<std::string> lines;
  std::stringstream in(markdown);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::string html;
  std::string paragraph;
  auto flush = [&] {
    if (!paragraph.empty()) html += "<p>" + inlineHtml(paragraph) + "</p>\n";
    paragraph.clear();
  };
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (line.empty()) {
      flush();
    } else if (line[0] == '#') {
      flush();
      const std::size_t level = std::min<std::size_t>(6, line.find_first_not_of('#'));
      const std::string h = "h" + std::to_string(level);
      html += "<" + h + ">" + inlineHtml(line.substr(std::min(line.size(), level + 1))) + "</" + h + ">\n";
    } else if (line.rfind("![", 0) == 0 && line.find("](") != std::string::npos && line.back() == ')') {
      flush();
      const std::size_t mid = line.find("](");
      const std::string alt = line.substr(2, mid - 2), src = line.substr(mid + 2, line.size() - mid - 3);
      const auto it = images.find(src);
      html += "<img src=\"" + (it != images.end() ? it->second : htmlEscaped(src)) + "\" alt=\"" + htmlEscaped(alt) +
              "\">\n";
    } else if (line.rfind("- ", 0) == 0) {
      flush();
      html += "<ul>\n";
      for (; i < lines.size() && lines[i].rfind("- ", 0) == 0; ++i)
        html += "<li>" + inlineHtml(lines[i].substr(2)) + "</li>\n";
      --i;
      html += "</ul>\n";
    } else if (line[0] == '|' && i + 1 < lines.size() && isTableSeparator(lines[i + 1])) {
      flush();
      const auto header = tableCells(line);
      const auto alignment = tableCells(lines[i + 1]);
      auto align = [&](std::size_t c) {
        return c < alignment.size() && !alignment[c].empty() && alignment[c].back() == ':' ? " class=\"num\"" : "";
      };
      html += "<table>\n<thead><tr>";
      for (std::size_t c = 0; c < header.size(); ++c)
        html += std::string("<th") + align(c) + ">" + inlineHtml(header[c]) + "</th>";
      html += "</tr></thead>\n<tbody>\n";
      for (i += 2; i < lines.size() && !lines[i].empty() && lines[i][0] == '|'; ++i) {
        const auto cells = tableCells(lines[i]);
        html += "<tr>";
        for (std::size_t c = 0; c < cells.size(); ++c)
          html += std::string("<td") + align(c) + ">" + inlineHtml(cells[c]) + "</td>";
        html += "</tr>\n";
      }
      --i;
      html += "</tbody>\n</table>\n";
    } else if (line[0] == '*' && line.back() == '*' && line.rfind("**", 0) != 0) {
      flush();
      html += "<p class=\"caption\">" + inlineHtml(line.substr(1, line.size() - 2)) + "</p>\n";
    } else {
      paragraph += (paragraph.empty() ? "" : " ") + line;
    }
  }
  flush();
  return html;
}

std::string number(double value, const char* format = "%.3f") {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  return buf;
}

std::string jsonValue(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string recordingSection(const evaluation::Evaluation& e) {
  const auto& gt = e.ground_truth;
  std::string md = "## Recording\n\n";
  md += "- ground truth: `" + gt.trajectory.source.string() + "` (" + gt.trajectory.description + ")\n";
  md += "- layout: " + gt.layout + ", " + std::to_string(gt.trajectory.size()) + " poses";
  const std::vector<double> d = evaluation::pathDistances(gt.trajectory.poses);
  if (!d.empty()) md += ", path " + number(d.back(), "%.1f") + " m";
  if (gt.trajectory.timestamps.size() > 1)
    md += ", " + number(gt.trajectory.timestamps.back() - gt.trajectory.timestamps.front(), "%.1f") + " s";
  md += "\n";
  for (const std::string& c : gt.conventions) md += "- " + c + "\n";
  return md + "\n";
}

// A method's run.json, when its estimate came from a `lidarloc run` method folder.
nlohmann::json runJsonOf(const evaluation::MethodEvaluation& m) {
  const fs::path file = m.estimate.source / "run.json";
  if (!fs::is_directory(m.estimate.source) || !fs::exists(file)) return {};
  return readJsonFile(file);
}

std::string parametersSection(const evaluation::Evaluation& e) {
  std::string md = "## Run parameters\n\n";
  for (const auto& m : e.methods) {
    md += "### " + m.method + "\n\n";
    md += "- estimate: `" + m.estimate.source.string() + "` (" + m.estimate.description + ")\n";
    md += "- associated: " + std::to_string(m.association.size()) + " of " +
          std::to_string(m.association.ground_truth_poses) + " ground-truth poses, by " +
          evaluation::associationModeName(m.association.mode) + "\n";
    for (const std::string& w : m.warnings) md += "- warning: " + w + "\n";
    const nlohmann::json run = runJsonOf(m);
    if (run.is_object()) {
      if (run.contains("lidarloc_version"))
        md += "- lidarloc version of the run: " + jsonValue(run["lidarloc_version"]) + "\n";
      if (run.contains("totals") && run["totals"].is_object()) {
        md += "- totals:";
        for (const auto& [key, value] : run["totals"].items()) md += " " + key + " " + jsonValue(value) + ";";
        md.pop_back();
        md += "\n";
      }
      if (run.contains("parameters") && run["parameters"].is_object() && !run["parameters"].empty()) {
        md += "\n| parameter | value |\n|---|---|\n";
        for (const auto& [key, value] : run["parameters"].items())
          md += "| " + key + " | `" + jsonValue(value) + "` |\n";
      }
    } else {
      md += "- no run.json: the parameters of this estimate are not known\n";
    }
    md += "\n";
  }
  return md;
}

constexpr const char* kStyle = R"(<style>
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; color: #1a1a1a; max-width: 1180px;
       margin: 2em auto; padding: 0 1.5em; line-height: 1.45; }
h1 { font-size: 1.8em; border-bottom: 2px solid #333; padding-bottom: .2em; }
h2 { margin-top: 2em; border-bottom: 1px solid #bbb; padding-bottom: .15em; }
table { border-collapse: collapse; margin: 1em 0; font-size: .92em; }
th, td { border: 1px solid #c8c8c8; padding: .3em .7em; text-align: left; }
th { background: #f0f0f0; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
tbody tr:nth-child(even) { background: #fafafa; }
code { background: #f3f3f3; padding: 0 .25em; border-radius: 3px; font-size: .92em; }
img { width: 100%; height: auto; border: 1px solid #ddd; margin-top: .8em; }
p.caption { color: #444; font-size: .95em; margin-top: .3em; }
</style>
)";

}  // namespace

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const unsigned b0 = static_cast<unsigned char>(bytes[i]);
    const unsigned b1 = i + 1 < bytes.size() ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    const unsigned b2 = i + 2 < bytes.size() ? static_cast<unsigned char>(bytes[i + 2]) : 0;
    const unsigned v = b0 << 16 | b1 << 8 | b2;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += i + 1 < bytes.size() ? kAlphabet[v >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::string markdownToHtml(const std::string& markdown) { return markdownToHtmlWith(markdown, {}); }

ReportDocuments buildReport(const ReportInput& input) {
  if (!input.evaluation) throw Error("a report needs an evaluation");
  const evaluation::Evaluation& e = *input.evaluation;
  const fs::path gt = fs::absolute(e.ground_truth.trajectory.source).lexically_normal();
  const std::string name = gt.has_filename() ? gt.filename().string() : gt.parent_path().filename().string();

  std::string md = "# lidarloc report: " + name + "\n\n";
  md += "Generated " + input.generated_at;
  if (!input.command_line.empty()) md += " by `" + input.command_line + "`";
  md += ".\n\nMethods: ";
  for (std::size_t i = 0; i < e.methods.size(); ++i)
    md += (i ? ", " : "") + std::string("**") + e.methods[i].method + "**";
  md += ".\n\n";
  md += recordingSection(e);
  md += "## Metrics\n\n" + evaluation::metricsMarkdown(e) + "\n";
  if (!input.metrics_folder.empty())
    md += "Every number with its unit: [metrics.json](" + input.metrics_folder + "/metrics.json), [metrics.csv](" +
          input.metrics_folder + "/metrics.csv); per-frame errors and drift segments in `" + input.metrics_folder +
          "/<method>/`.\n\n";
  md += "## Figures\n\n";
  std::map<std::string, std::string> embedded;
  for (std::size_t i = 0; i < input.figures.size(); ++i) {
    const ReportFigure& f = input.figures[i];
    md += "![Figure " + std::to_string(i + 1) + "](" + f.file + ")\n\n*Figure " + std::to_string(i + 1) + ". " +
          f.caption + "*\n\n";
    embedded[f.file] = "data:image/png;base64," + base64(f.png);
  }
  md += parametersSection(e);
  md += "## Versions\n\n| component | version |\n|---|---|\n";
  for (const auto& [component, version] : input.versions) md += "| " + component + " | " + version + " |\n";

  ReportDocuments docs;
  docs.markdown = md;
  docs.html = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>lidarloc report: " +
              htmlEscaped(name) + "</title>\n" + kStyle + "</head>\n<body>\n" + markdownToHtmlWith(md, embedded) +
              "</body>\n</html>\n";
  return docs;
}

}  // namespace lidarloc::plots
