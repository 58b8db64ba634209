#include "pipeline/results/csv_table.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/common/text_lines.h"

namespace lidarloc::results {
namespace fs = std::filesystem;

CsvTable::CsvTable(const fs::path& file, const char* what) : file_(file) {
  std::istringstream in(readTextFile(file, kTableTextBytes, what));
  std::string line;
  if (!std::getline(in, line)) throw InputError(file, "empty: expected a header line");
  std::size_t line_no = 1;
  auto fields = [&] {
    try {
      return csvFields(line);
    } catch (const std::invalid_argument& e) {
      throw InputError(file, line_no, e.what());
    }
  };
  columns_ = fields();
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    Row row{line_no, fields()};
    if (row.fields.size() != columns_.size())
      throw InputError(file, line_no,
                       "expected " + std::to_string(columns_.size()) + " fields as in the header, got " +
                           std::to_string(row.fields.size()));
    rows_.push_back(std::move(row));
  }
}

std::optional<std::size_t> CsvTable::index(const std::string& column) const {
  const auto it = std::find(columns_.begin(), columns_.end(), column);
  if (it == columns_.end()) return std::nullopt;
  return static_cast<std::size_t>(it - columns_.begin());
}

void CsvTable::require(const std::string& column) const {
  if (!has(column)) throw InputError(file_, 1, "no " + column + " column in the header");
}

void CsvTable::fail(std::size_t row, const std::string& message) const {
  throw InputError(file_, rows_[row].line, message);
}

double CsvTable::number(std::size_t row, const std::string& column, double fallback) const {
  const auto col = index(column);
  if (!col) return fallback;
  const std::string& text = field(row, *col);
  double v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(v))
    fail(row, column + " is not a number: '" + text.substr(0, 40) + "'");
  return v;
}

std::size_t CsvTable::count(std::size_t row, const std::string& column) const {
  const double v = number(row, column, 0);
  if (v < 0 || v != std::floor(v) || v > 9e15)
    fail(row, column + " is not a count: '" + field(row, *index(column)).substr(0, 40) + "'");
  return static_cast<std::size_t>(v);
}

std::int64_t CsvTable::integer(std::size_t row, const std::string& column) const {
  const double v = number(row, column, 0);
  if (v != std::floor(v) || std::abs(v) > 9e15)
    fail(row, column + " is not an integer: '" + field(row, *index(column)).substr(0, 40) + "'");
  return static_cast<std::int64_t>(v);
}

bool CsvTable::flag(std::size_t row, const std::string& column, bool fallback) const {
  const auto col = index(column);
  if (!col) return fallback;
  const std::string& text = field(row, *col);
  if (text != "0" && text != "1") fail(row, column + " must be 0 or 1, got '" + text.substr(0, 40) + "'");
  return text == "1";
}

std::string CsvTable::text(std::size_t row, const std::string& column) const {
  const auto col = index(column);
  return col ? field(row, *col) : std::string();
}

}  // namespace lidarloc::results
