#pragma once
// The report of an evaluation: a self-contained HTML page (figures embedded) and its
// Markdown twin (figures as files beside it), with the metrics table, every figure,
// the parameters of each run and the versions that made it.
#include <string>
#include <utility>
#include <vector>

#include "pipeline/evaluation/evaluation.h"

namespace lidarloc::plots {

struct ReportFigure {
  std::string file;  // path relative to the report, e.g. "figures/01_path.png"
  std::string caption;
  std::string png;  // the PNG's bytes, embedded in the HTML
};

struct ReportInput {
  const evaluation::Evaluation* evaluation = nullptr;
  std::vector<ReportFigure> figures;
  std::vector<std::pair<std::string, std::string>> versions;  // component, version
  std::string command_line;
  std::string generated_at;    // e.g. "2024-05-01 12:00:00 UTC"
  std::string metrics_folder;  // relative path of metrics.json etc.
};

struct ReportDocuments {
  std::string html;
  std::string markdown;
};

// Throws Error when the input lacks an evaluation.
ReportDocuments buildReport(const ReportInput& input);

// The Markdown lidarloc writes (headings, paragraphs, "- " lists, pipe tables, **bold**
// and `code`) as HTML; everything else is escaped text.
std::string markdownToHtml(const std::string& markdown);

std::string base64(const std::string& bytes);

}  // namespace lidarloc::plots
