#include "pipeline/sweep/plan.h"

#include <algorithm>
#include <set>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/registration/parameters.h"

namespace lidarloc::sweep {
using nlohmann::json;
namespace fs = std::filesystem;
namespace {

const char* const kAlignments[] = {"none", "origin", "se3", "sim3"};

class PlanReader {
 public:
  PlanReader(const fs::path& file, const PlanVocabulary& vocabulary) : file_(file), vocabulary_(vocabulary) {}

  Plan read(const json& doc) {
    if (!doc.is_object()) fail("", "expected an object with recordings, methods and eval");
    onlyKeys(doc, "", {"recordings", "methods", "localization", "eval"});
    if (!doc.contains("recordings")) fail("recordings", "missing: the recordings to run on");
    if (!doc.contains("methods") && !doc.contains("localization"))
      fail("methods", "missing: the methods to run (or localization)");
    Plan plan;
    readRecordings(doc["recordings"], plan);
    if (doc.contains("methods")) readMethods(doc["methods"], plan);
    if (doc.contains("localization")) readLocalization(doc["localization"], plan);
    if (doc.contains("eval")) plan.eval = readEval(doc["eval"]);
    std::set<std::string> names;
    for (const PlanMethod& m : plan.methods)
      for (const auto& [name, value] : m.parameters.items()) names.insert(name);
    plan.parameter_names.assign(names.begin(), names.end());
    return plan;
  }

 private:
  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    throw InputError(file_, key.empty() ? message : key + ": " + message);
  }

  void onlyKeys(const json& object, const std::string& where, std::initializer_list<const char*> known) const {
    for (auto it = object.begin(); it != object.end(); ++it) {
      const std::string& key = it.key();
      if (std::any_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) continue;
      std::string list;
      for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      fail(where.empty() ? key : where + "." + key, "unknown key (known: " + list + ")");
    }
  }

  static bool isScalar(const json& v) { return v.is_number() || v.is_string() || v.is_boolean(); }

  // {k: v or [v, ...]}: every combination, the first key varying slowest.
  std::vector<json> product(const json& grid, const std::string& where) const {
    std::vector<json> sets = {json::object()};
    for (const auto& [key, value] : grid.items()) {
      const std::string at = where + "." + key;
      std::vector<json> values;
      if (value.is_array()) {
        if (value.empty()) fail(at, "an empty list (give at least one value)");
        for (const json& v : value) {
          if (!isScalar(v)) fail(at, "a list of values (numbers, strings or booleans), not " + jsonForMessage(v));
          values.push_back(v);
        }
      } else if (isScalar(value)) {
        values.push_back(value);
      } else {
        fail(at, "a value or a list of values, not " + jsonForMessage(value));
      }
      std::vector<json> grown;
      for (const json& set : sets)
        for (const json& v : values) {
          json next = set;
          next[key] = v;
          grown.push_back(std::move(next));
        }
      sets = std::move(grown);
    }
    return sets;
  }

  void readRecordings(const json& list, Plan& plan) const {
    if (!list.is_array() || list.empty()) fail("recordings", "expected a list of {path: ...} or {simulate: {...}}");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string at = "recordings[" + std::to_string(i) + "]";
      const json& item = list[i];
      if (!item.is_object() || item.size() != 1 || !(item.contains("path") || item.contains("simulate")))
        fail(at, "expected {path: FOLDER_OR_BAG} or {simulate: {option: value, ...}}");
      if (item.contains("path")) {
        if (!item["path"].is_string() || item["path"].get<std::string>().empty()) fail(at + ".path", "expected a path");
        PlanRecording r;
        r.path = item["path"].get<std::string>();
        if (r.path.is_relative()) r.path = file_.parent_path() / r.path;
        r.label = item["path"].get<std::string>();
        plan.recordings.push_back(std::move(r));
        continue;
      }
      const json& options = item["simulate"];
      if (!options.is_object()) fail(at + ".simulate", "expected {option: value or [values], ...}");
      for (const auto& [key, value] : options.items())
        if (key == "out" || key == "force" || key == "list" || !vocabulary_.simulate_option(key))
          fail(at + ".simulate." + key, "not an option of lidarloc simulate (see lidarloc simulate --help)");
      for (json& drive : product(options, at + ".simulate")) {
        PlanRecording r;
        for (const auto& [key, value] : drive.items())
          r.label += (r.label.empty() ? "" : " ") + key + "=" + valueText(value);
        if (r.label.empty()) r.label = "simulate (defaults)";
        if (drive.contains("seed")) r.seed = valueText(drive["seed"]);
        r.simulate = std::move(drive);
        plan.recordings.push_back(std::move(r));
      }
    }
  }

  void readMethods(const json& methods, Plan& plan) const {
    if (!methods.is_object() || methods.empty())
      fail("methods", "expected {method: {parameter: value or [values]}, ...}");
    for (const auto& [name, grid] : methods.items()) {
      const std::string at = "methods." + name;
      if (std::find(vocabulary_.methods.begin(), vocabulary_.methods.end(), name) == vocabulary_.methods.end()) {
        std::string list;
        for (const std::string& m : vocabulary_.methods) list += (list.empty() ? "" : ", ") + m;
        fail(at, "unknown method (known: " + list + ")");
      }
      std::vector<json> sets;
      if (grid.is_null()) {
        sets.push_back(json::object());
      } else if (grid.is_object()) {
        sets = product(grid, at);
      } else if (grid.is_array() && !grid.empty()) {
        // Listed combinations, each a {parameter: value} of its own.
        for (std::size_t i = 0; i < grid.size(); ++i) {
          const std::string item = at + "[" + std::to_string(i) + "]";
          if (!grid[i].is_object()) fail(item, "expected {parameter: value, ...}");
          for (const auto& [key, value] : grid[i].items())
            if (!isScalar(value)) fail(item + "." + key, "expected one value, not " + jsonForMessage(value));
          sets.push_back(grid[i]);
        }
      } else {
        fail(at, "expected {parameter: value or [values]} (the full product) or a list of {parameter: value}");
      }
      for (json& set : sets) {
        try {
          vocabulary_.check_parameters(name, set);
        } catch (const Error& e) {
          fail(at, e.what());
        }
        plan.methods.push_back({name, std::move(set)});
      }
    }
  }

  // {init: ..., map_voxel: ..., localize parameter: ...}, each a value or a list.
  void readLocalization(const json& grid, Plan& plan) const {
    if (!grid.is_object())
      fail("localization", "expected {init: gt or [gt, global], map_voxel: ..., localize parameter: ...}");
    if (std::none_of(plan.recordings.begin(), plan.recordings.end(),
                     [](const PlanRecording& r) { return r.simulate.is_object(); }))
      fail("localization", "localizes simulated drives only (in a survey map of their town), and the plan has none");
    for (json& set : product(grid, "localization")) {
      json parameters = set;
      if (set.contains(kLocalizeInit) && !set[kLocalizeInit].is_string())
        fail(std::string("localization.") + kLocalizeInit,
             "expected gt, global or X,Y,Z,YAW_DEG, not " + jsonForMessage(set[kLocalizeInit]));
      if (set.contains(kLocalizeMapVoxel) &&
          !(set[kLocalizeMapVoxel].is_number() && set[kLocalizeMapVoxel].get<double>() > 0))
        fail(std::string("localization.") + kLocalizeMapVoxel,
             "expected a map resolution in metres above 0, not " + jsonForMessage(set[kLocalizeMapVoxel]));
      parameters.erase(kLocalizeInit);
      parameters.erase(kLocalizeMapVoxel);
      try {
        vocabulary_.check_parameters(kLocalizeMethod, parameters);
      } catch (const Error& e) {
        fail("localization", e.what());
      }
      plan.methods.push_back({kLocalizeMethod, std::move(set)});
    }
  }

  PlanEval readEval(const json& eval) const {
    if (!eval.is_object()) fail("eval", "expected {align: ..., segments: [...]}");
    onlyKeys(eval, "eval", {"align", "segments"});
    PlanEval e;
    if (eval.contains("align")) {
      const json& align = eval["align"];
      if (!align.is_string() ||
          std::none_of(std::begin(kAlignments), std::end(kAlignments), [&](const char* a) { return align == a; }))
        fail("eval.align", "expected none, origin, se3 or sim3, not " + jsonForMessage(align));
      e.align = align.get<std::string>();
    }
    if (eval.contains("segments")) {
      const json& segments = eval["segments"];
      const json list = segments.is_array() ? segments : json::array({segments});
      if (list.empty()) fail("eval.segments", "an empty list (give segment lengths in metres)");
      for (const json& s : list) {
        if (!s.is_number() || !(s.get<double>() > 0))
          fail("eval.segments", "expected lengths in metres above 0, not " + jsonForMessage(s));
        e.segments.push_back(s.get<double>());
      }
    }
    return e;
  }

  fs::path file_;
  const PlanVocabulary& vocabulary_;
};

}  // namespace

Plan readPlan(const fs::path& file, const PlanVocabulary& vocabulary) {
  return planFromJson(readJsonOrYaml(file), file, vocabulary);
}

Plan planFromJson(const json& document, const fs::path& file, const PlanVocabulary& vocabulary) {
  return PlanReader(file, vocabulary).read(document);
}

std::vector<Cell> cellsOf(const Plan& plan) {
  std::vector<Cell> cells;
  for (std::size_t r = 0; r < plan.recordings.size(); ++r)
    for (std::size_t m = 0; m < plan.methods.size(); ++m)
      if (plan.methods[m].name != kLocalizeMethod || plan.recordings[r].simulate.is_object()) cells.push_back({r, m});
  return cells;
}

std::string valueText(const json& value) {
  if (value.is_string()) return value.get<std::string>();
  return value.dump();
}

}  // namespace lidarloc::sweep
