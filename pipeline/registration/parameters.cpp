#include "pipeline/registration/parameters.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <thread>
#include <optional>

#include "pipeline/common/inputs.h"
#include "pipeline/common/assets.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"

namespace lidarloc {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string joined(const std::vector<std::string>& words) {
  std::string text;
  for (const std::string& w : words) text += (text.empty() ? "" : ", ") + w;
  return text;
}

const char* kindOf(const json& v) {
  if (v.is_boolean()) return "true or false";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "a list";
  if (v.is_object()) return "an object";
  return "null";
}

bool sameKind(const json& a, const json& b) {
  return (a.is_boolean() && b.is_boolean()) || (a.is_number() && b.is_number()) || (a.is_string() && b.is_string()) ||
         (a.is_array() && b.is_array()) || (a.is_object() && b.is_object());
}

// A parameter file holds a few hundred values; more nodes than this come from
// aliases expanding exponentially ("billion laughs"), not from a configuration.
constexpr std::size_t kMaxYamlNodes = 100000;

// Converts a YAML document to JSON with the file's name for errors: nesting and
// node count are bounded (recursive or exponential aliases end here, not in a stack
// overflow), and numbers beyond double's range are errors naming the key.
class YamlConverter {
 public:
  explicit YamlConverter(const fs::path& file) : file_(file) {}

  json convert(const YAML::Node& node, const std::string& key = "", std::size_t depth = 0) {
    if (depth >= kMaxJsonDepth)
      throw InputError(file_, "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels at '" +
                                  key.substr(0, 200) + "' (or an alias that contains itself)");
    if (++nodes_ > kMaxYamlNodes)
      throw InputError(file_,
                       "more than " + std::to_string(kMaxYamlNodes) + " values (aliases expanding without end?)");
    switch (node.Type()) {
      case YAML::NodeType::Map: {
        json object = json::object();
        for (const auto& item : node) {
          const std::string name = item.first.IsScalar() ? item.first.Scalar() : "?";
          object[name] = convert(item.second, key.empty() ? name : key + "." + name, depth + 1);
        }
        return object;
      }
      case YAML::NodeType::Sequence: {
        json array = json::array();
        for (const auto& item : node)
          array.push_back(convert(item, key + "[" + std::to_string(array.size()) + "]", depth + 1));
        return array;
      }
      case YAML::NodeType::Scalar:
        return scalar(node, key);
      default:
        return nullptr;
    }
  }

 private:
  // YAML scalars carry no type; read them the way YAML 1.2's core schema does, and
  // keep quoted scalars as strings.
  json scalar(const YAML::Node& node, const std::string& key) const {
    const std::string& text = node.Scalar();
    if (node.Tag() == "!") return text;
    const std::string low = lower(text);
    if (low == "true") return true;
    if (low == "false") return false;
    if (low == "null" || low == "~" || text.empty()) return nullptr;
    char* end = nullptr;
    errno = 0;
    const long long integer = std::strtoll(text.c_str(), &end, 10);
    const bool is_integer = end == text.c_str() + text.size();
    if (is_integer && errno != ERANGE) return integer;
    errno = 0;
    const double real = std::strtod(text.c_str(), &end);
    if (end != text.c_str() + text.size()) return text;
    if (errno == ERANGE && std::abs(real) > 1.0)
      throw InputError(file_, key + ": " + text.substr(0, 40) + " is out of range for a number");
    return std::isfinite(real) ? json(real) : json(text);
  }

  fs::path file_;
  std::size_t nodes_ = 0;
};

// A numeric parameter's documented range; "cores" as its maximum is this machine's
// hardware threads (what a thread count can use). nullopt when the entry has none.
std::optional<std::pair<double, double>> rangeOf(const json& entry) {
  if (!entry.contains("range") || !entry["range"].is_array() || entry["range"].size() != 2 ||
      !entry["range"][0].is_number())
    return std::nullopt;
  const json& max = entry["range"][1];
  const double cores = std::max(1u, std::thread::hardware_concurrency());
  if (max.is_string() && max.get<std::string>() == "cores")
    return std::make_pair(entry["range"][0].get<double>(), cores);
  if (!max.is_number()) return std::nullopt;
  return std::make_pair(entry["range"][0].get<double>(), max.get<double>());
}

std::string rangeText(const json& entry) {
  const auto range = rangeOf(entry);
  const bool cores = entry["range"][1].is_string();
  return "[" + jsonForMessage(entry["range"][0]) + ", " +
         (cores ? "cores = " + std::to_string(static_cast<int>(range->second)) : jsonForMessage(entry["range"][1])) +
         "]";
}

}  // namespace

json readJsonOrYaml(const fs::path& file) {
  const std::string ext = lower(file.extension().string());
  if (ext != ".yaml" && ext != ".yml") return readJsonFile(file);
  const std::string text = readTextFile(file, kConfigTextBytes, "YAML file");
  try {
    return YamlConverter(file).convert(YAML::Load(text));
  } catch (const YAML::Exception& e) {
    throw InputError(file, static_cast<std::size_t>(e.mark.line + 1), "invalid YAML: " + e.msg);
  }
}

// ---------------------------------------------------------------- defaults
const ParameterDefaults& ParameterDefaults::builtin() {
  static const ParameterDefaults defaults = load(assetsDir() / "config" / "registration.json");
  return defaults;
}

ParameterDefaults ParameterDefaults::load(const fs::path& file) {
  if (!fs::exists(file)) throw InputError(file, "registration defaults not found (set LIDARLOC_ASSETS_DIR?)");
  const json doc = readJsonOrYaml(file);
  if (!doc.is_object()) throw InputError(file, "expected an object of sections");
  ParameterDefaults defaults;
  defaults.file_ = file;
  for (const auto& [name, section] : doc.items()) {
    if (!section.is_object() || !section.contains("summary") || !section.contains("parameters") ||
        !section["parameters"].is_object())
      throw InputError(file, "section '" + name + "' needs \"summary\" and an object \"parameters\"");
    for (const auto& [key, entry] : section["parameters"].items()) {
      if (!entry.is_object() || !entry.contains("value") || !entry.contains("doc"))
        throw InputError(file, "parameter '" + name + "." + key + "' needs \"value\" and \"doc\"");
      if (!entry["value"].is_number()) continue;
      const auto range = rangeOf(entry);
      if (!range)
        throw InputError(
            file, "parameter '" + name + "." + key + "' needs \"range\": [min, max] (max a number or \"cores\")");
      if (!(entry["value"].get<double>() >= range->first && entry["value"].get<double>() <= range->second))
        throw InputError(file, "parameter '" + name + "." + key + "': its value lies outside its range");
    }
    defaults.sections_[name] = section;
  }
  return defaults;
}

std::vector<std::string> ParameterDefaults::sections() const {
  std::vector<std::string> names;
  for (const auto& [name, section] : sections_.items()) names.push_back(name);
  return names;
}

std::string ParameterDefaults::summary(const std::string& section) const {
  return sections_.at(section).at("summary").get<std::string>();
}

const json& ParameterDefaults::documented(const std::string& section) const {
  if (!has(section)) throw Error(file_.string() + ": no section '" + section + "'");
  return sections_.at(section).at("parameters");
}

json ParameterDefaults::values(const std::string& section) const {
  json result = json::object();
  for (const auto& [key, entry] : documented(section).items()) result[key] = entry.at("value");
  return result;
}

json ParameterDefaults::merged(const std::string& section, const json& overrides) const {
  json result = values(section);
  if (overrides.is_null()) return result;
  if (!overrides.is_object()) throw Error(section + ": parameters must be given as {name: value}");
  for (const auto& [key, value] : overrides.items()) {
    if (!result.contains(key)) {
      std::vector<std::string> known;
      for (const auto& [k, v] : result.items()) known.push_back(k);
      throw Error(section + ": unknown parameter '" + key + "' (parameters: " + joined(known) + ")");
    }
    if (!sameKind(result[key], value))
      throw Error(section + "." + key + ": expects " + kindOf(result[key]) + ", got " + jsonForMessage(value));
    const json& entry = documented(section).at(key);
    if (const auto range = rangeOf(entry); range && value.is_number()) {
      const double v = value.get<double>();
      if (!(v >= range->first && v <= range->second))
        throw Error(section + "." + key + ": " + jsonForMessage(value) + " is outside its range " + rangeText(entry) +
                    " (documented in " + file_.string() + ")");
    }
    result[key] = value;
  }
  return result;
}

// ---------------------------------------------------------------- overrides
void ParameterOverrides::add(const std::string& section, const std::string& key, json value,
                             const std::string& origin) {
  values_[section][key] = std::move(value);
  std::vector<std::string>& origins = origins_[section];
  if (std::find(origins.begin(), origins.end(), origin) == origins.end()) origins.push_back(origin);
}

void ParameterOverrides::addFile(const fs::path& file) {
  const json doc = readJsonOrYaml(file);
  if (!doc.is_object()) throw InputError(file, "expected sections of parameters: {method: {name: value}}");
  for (const auto& [section, params] : doc.items()) {
    if (!params.is_object()) throw InputError(file, "section '" + section + "' must map parameter names to values");
    for (const auto& [key, value] : params.items()) add(section, key, value, file.string());
  }
}

void ParameterOverrides::addAssignment(const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  const std::size_t dot = assignment.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq)
    throw Error("--set " + assignment + ": expected SECTION.NAME=VALUE (e.g. pcl-icp.max_iterations=30)");
  const std::string text = assignment.substr(eq + 1);
  json value = json::parse(text, nullptr, false);
  if (value.is_discarded()) value = text;
  add(assignment.substr(0, dot), assignment.substr(dot + 1, eq - dot - 1), std::move(value), "--set");
}

json ParameterOverrides::section(const std::string& name) const {
  return values_.contains(name) ? values_.at(name) : json::object();
}

std::vector<std::string> ParameterOverrides::sections() const {
  std::vector<std::string> names;
  for (const auto& [name, v] : values_.items()) names.push_back(name);
  return names;
}

std::string ParameterOverrides::origin(const std::string& section) const {
  const auto it = origins_.find(section);
  return it == origins_.end() ? std::string() : joined(it->second);
}

// ---------------------------------------------------------------- reader
ParameterReader::ParameterReader(std::string owner, const json& params) : owner_(std::move(owner)), params_(params) {}

const json& ParameterReader::at(const std::string& key) const {
  if (!params_.is_object() || !params_.contains(key)) throw Error(owner_ + ": missing parameter '" + key + "'");
  return params_.at(key);
}

double ParameterReader::number(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_number()) throw Error(owner_ + "." + key + ": expects a number, got " + jsonForMessage(v));
  return v.get<double>();
}

double ParameterReader::positive(const std::string& key, bool zero_allowed) const {
  const double v = number(key);
  if (!std::isfinite(v) || v < 0 || (v == 0 && !zero_allowed))
    throw Error(owner_ + "." + key + ": must be " + (zero_allowed ? ">= 0" : "> 0") + ", got " +
                jsonForMessage(at(key)));
  return v;
}

int ParameterReader::integer(const std::string& key, int minimum) const {
  const double v = number(key);
  if (v != std::floor(v) || v < minimum || v > 1e9)
    throw Error(owner_ + "." + key + ": expects a whole number >= " + std::to_string(minimum) + ", got " +
                jsonForMessage(at(key)));
  return static_cast<int>(v);
}

double ParameterReader::ratio(const std::string& key) const {
  const double v = number(key);
  if (!(v >= 0 && v <= 1)) throw Error(owner_ + "." + key + ": must lie in [0, 1], got " + jsonForMessage(at(key)));
  return v;
}

bool ParameterReader::flag(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_boolean()) throw Error(owner_ + "." + key + ": expects true or false, got " + jsonForMessage(v));
  return v.get<bool>();
}

std::string ParameterReader::text(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_string()) throw Error(owner_ + "." + key + ": expects a string, got " + jsonForMessage(v));
  return v.get<std::string>();
}

std::string ParameterReader::choice(const std::string& key, const std::vector<std::string>& allowed) const {
  const std::string v = text(key);
  if (std::find(allowed.begin(), allowed.end(), v) == allowed.end())
    throw Error(owner_ + "." + key + ": '" + v + "' is not one of " + joined(allowed));
  return v;
}

}  // namespace lidarloc
