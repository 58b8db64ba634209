#include "pipeline/common/json_io.h"

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"

namespace lidarloc {
namespace fs = std::filesystem;
using nlohmann::json;

nlohmann::json parseJsonText(const std::string& text, const fs::path& file) {
  // The parser's callback sees the depth before any value is built, so a hostile
  // file stops at kMaxJsonDepth instead of building (and later walking) a deep tree.
  bool too_deep = false;
  const json::parser_callback_t limit = [&](int depth, json::parse_event_t event, json&) {
    if ((event == json::parse_event_t::object_start || event == json::parse_event_t::array_start) &&
        static_cast<std::size_t>(depth) >= kMaxJsonDepth)
      too_deep = true;
    return !too_deep;
  };
  json value;
  try {
    value = json::parse(text, limit);
  } catch (const json::exception& e) {
    if (!too_deep) throw InputError(file, std::string("not valid JSON: ") + e.what());
  }
  if (too_deep) throw InputError(file, "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  return value;
}

nlohmann::json readJsonFile(const fs::path& file) {
  return parseJsonText(readTextFile(file, kConfigTextBytes, "JSON file"), file);
}

std::string jsonForMessage(const nlohmann::json& value) {
  std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > 80) text = text.substr(0, 77) + "...";
  return text;
}

std::string dumpJson(const nlohmann::json& value) {
  return value.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

}  // namespace lidarloc
