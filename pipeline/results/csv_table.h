#pragma once
// A CSV table of a run folder (frames.csv, loops.csv) as read: columns found by name in
// any order, every row with as many fields as the header, each value checked as it is
// taken. Every error is an InputError naming the file and the line.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lidarloc::results {

class CsvTable {
 public:
  // Reads the file (blank lines skipped); `what` names its kind in messages.
  CsvTable(const std::filesystem::path& file, const char* what);

  const std::vector<std::string>& columns() const { return columns_; }
  bool has(const std::string& column) const { return index(column).has_value(); }
  std::size_t rows() const { return rows_.size(); }
  // InputError (line 1) unless the header has this column.
  void require(const std::string& column) const;

  // The value of a column in a row; `fallback` where the table has no such column.
  double number(std::size_t row, const std::string& column, double fallback) const;
  std::size_t count(std::size_t row, const std::string& column) const;         // 0 when absent
  std::int64_t integer(std::size_t row, const std::string& column) const;      // 0 when absent
  bool flag(std::size_t row, const std::string& column, bool fallback) const;  // 0 or 1
  std::string text(std::size_t row, const std::string& column) const;          // "" when absent

  // An InputError at the row's line.
  [[noreturn]] void fail(std::size_t row, const std::string& message) const;

 private:
  std::optional<std::size_t> index(const std::string& column) const;
  const std::string& field(std::size_t row, std::size_t column) const { return rows_[row].fields[column]; }

  struct Row {
    std::size_t line = 0;
    std::vector<std::string> fields;
  };
  std::filesystem::path file_;
  std::vector<std::string> columns_;
  std::vector<Row> rows_;
};

}  // namespace lidarloc::results
