#pragma once
// An experiment plan for `lidarloc sweep`: recordings (paths, or simulated drives whose
// option lists expand), methods with parameter grids, and eval options; and the cells
// it expands to, one per recording, method and parameter set. See docs/sweep.md.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace lidarloc::sweep {

// One recording of the plan: a path (any layout lidarloc reads), or the options of a
// simulated drive ({"town": "suburb", "seed": 2, ...}, keys as simulate's options without
// the dashes), made once for every cell that uses it.
struct PlanRecording {
  std::filesystem::path path;
  nlohmann::json simulate;  // an object when simulated, else null
  std::string label;        // "suburb vlp16 frames=20 seed=1", or the path
  std::string seed;         // the simulated drive's seed, empty for a path
};

// The pseudo-method of the plan's localization cells: `lidarloc localize` of a simulated
// drive in a survey map of its town (`lidarloc map --town`), made once per town and map
// resolution. Its parameters: init (localize's --init), map_voxel (map's --voxel) and
// those of the 'localize' parameter section.
inline constexpr const char* kLocalizeMethod = "localize";
inline constexpr const char* kLocalizeInit = "init";
inline constexpr const char* kLocalizeMapVoxel = "map_voxel";

// One parameter set of a method: {name: value} (empty: its defaults).
struct PlanMethod {
  std::string name;
  nlohmann::json parameters = nlohmann::json::object();
};

// eval's options: --align and --segments.
struct PlanEval {
  std::string align = "origin";
  std::vector<double> segments;  // empty: eval's default lengths
};

struct Plan {
  std::vector<PlanRecording> recordings;
  std::vector<PlanMethod> methods;  // every parameter set of every method, in the plan's order
  PlanEval eval;
  std::vector<std::string> parameter_names;  // every parameter some set gives, sorted
};

// What the plan reader checks its names against, so that a wrong key is an error
// when the plan is read, not when a cell runs.
struct PlanVocabulary {
  std::vector<std::string> methods;                         // registration methods
  std::function<bool(const std::string&)> simulate_option;  // a simulate option, without dashes
  // Throws Error naming the method and the key for an unknown parameter or a value of
  // the wrong type.
  std::function<void(const std::string& method, const nlohmann::json& parameters)> check_parameters;
};

// The plan file (YAML or JSON): InputError naming the file and the key for an unknown
// key, a wrong type, an empty list or a plan without recordings or methods. Relative
// recording paths are relative to the plan's folder.
Plan readPlan(const std::filesystem::path& file, const PlanVocabulary& vocabulary);
// The same for the plan's document as read from `file` (a sweep keeps it in its folder).
Plan planFromJson(const nlohmann::json& document, const std::filesystem::path& file, const PlanVocabulary& vocabulary);

struct Cell {
  std::size_t recording;  // index into Plan::recordings
  std::size_t method;     // index into Plan::methods
};
// Every recording x parameter set, recordings outermost; localization sets with the
// simulated recordings only (a path has no town to survey).
std::vector<Cell> cellsOf(const Plan& plan);

// A parameter value as it appears in a table and on a --set: 0.5, true, "a".
std::string valueText(const nlohmann::json& value);

}  // namespace lidarloc::sweep
