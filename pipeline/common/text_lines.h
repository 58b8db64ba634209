#pragma once
// Line-oriented text files (pose files, times, transforms, calibration, pair files):
// their data lines and the numbers on a line; fields of the CSV files lidarloc writes.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace lidarloc {

// The finite decimals of a line, separated by spaces, tabs or commas;
// std::invalid_argument naming the first token that is not one.
std::vector<double> parseNumbers(std::string_view line);
// The same, exactly `expected` of them (`what` names them in the message).
std::vector<double> parseNumbers(std::string_view line, std::size_t expected, const char* what);

// A field of a CSV line: quoted (quotes doubled) where it holds a comma, a quote or a
// line break.
std::string csvField(const std::string& text);
// The fields of a CSV line as csvField writes them: split at commas outside quotes,
// quoted fields unquoted, a trailing carriage return dropped. std::invalid_argument
// when a quote is not closed.
std::vector<std::string> csvFields(std::string_view line);
// Text for HTML: & < > and " as entities.
std::string htmlEscaped(const std::string& text);

// Calls fn(line, line_number) for each line of the text file (at most max_bytes; `what`
// names its kind) that is neither blank nor a comment (#). An std::invalid_argument
// thrown by fn becomes an InputError naming the file and the line.
using DataLineVisitor = std::function<void(const std::string& line, std::size_t line_number)>;
void forEachDataLine(const std::filesystem::path& path, std::size_t max_bytes, const char* what,
                     const DataLineVisitor& fn);

}  // namespace lidarloc
