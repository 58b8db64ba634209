#include "pipeline/common/text_lines.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"

namespace lidarloc {
namespace {

bool separates(char c) { return c == ' ' || c == '\t' || c == ',' || c == '\r'; }

bool isBlankOrComment(const std::string& line) {
  for (char c : line) {
    if (c == '#') return true;
    if (c != ' ' && c != '\t' && c != '\r') return false;
  }
  return true;
}

}  // namespace

std::vector<double> parseNumbers(std::string_view line) {
  std::vector<double> values;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && separates(line[i])) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && !separates(line[j])) ++j;
    const std::string token(line.substr(i, j - i));
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size()) throw std::invalid_argument("not a number: '" + token + "'");
    if (!std::isfinite(v)) throw std::invalid_argument("non-finite value: '" + token + "'");
    values.push_back(v);
    i = j;
  }
  return values;
}

std::vector<double> parseNumbers(std::string_view line, std::size_t expected, const char* what) {
  std::vector<double> values = parseNumbers(line);
  if (values.size() != expected)
    throw std::invalid_argument("expected " + std::to_string(expected) + " numbers (" + what + "), got " +
                                std::to_string(values.size()));
  return values;
}

std::string htmlEscaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::vector<std::string> csvFields(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c != '"')
        fields.back() += c;
      else if (i + 1 < line.size() && line[i + 1] == '"')
        fields.back() += '"', ++i;
      else
        quoted = false;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  if (quoted) throw std::invalid_argument("a quoted field is not closed");
  return fields;
}

void forEachDataLine(const std::filesystem::path& path, std::size_t max_bytes, const char* what,
                     const DataLineVisitor& fn) {
  const std::string text = readTextFile(path, max_bytes, what);
  std::size_t number = 0;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    ++number;
    if (isBlankOrComment(line)) continue;
    try {
      fn(line, number);
    } catch (const std::invalid_argument& e) {
      throw InputError(path, number, e.what());
    }
  }
}

}  // namespace lidarloc
