#pragma once
// A sweep's folder (DIR of `lidarloc sweep PLAN --out DIR`): its parts, its lock, the
// plan as read with every cell's identity, and the commands of one cell (simulate once
// per drive, then run and eval), which both engines run. See docs/sweep.md.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/sweep/cells.h"
#include "pipeline/sweep/plan.h"

namespace lidarloc::app::sweep_folder {

inline constexpr const char* kPlanFile = "plan.json";
inline constexpr const char* kLockFile = ".lidarloc-sweep.lock";
inline constexpr const char* kCellRecord = "cell.json";
// The Slurm engine's files: what the tasks run, the jobs, their logs.
inline constexpr const char* kSlurmFolder = "slurm";

// A file the sweep wrote into its folder, read without noting it as an input of this
// command: the folder and its cells are written again.
nlohmann::json readSweepFile(const std::filesystem::path& file);

// The sweep's folder, created (or taken over) and locked: one sweep at a time in it.
class SweepFolder {
 public:
  // kNone: the Slurm engine's array tasks, which write only their own cells while the
  // sweep that submitted them stands for the folder.
  enum class Lock { kRefuseIfHeld, kWaitIfHeld, kNone };
  // Refuses a folder lidarloc did not make that holds one of the sweep's names, and a
  // folder another sweep holds (kRefuseIfHeld) or waits for it (kWaitIfHeld).
  SweepFolder(const std::filesystem::path& dir, const OutputPolicy& policy, Lock lock = Lock::kRefuseIfHeld);
  ~SweepFolder();
  SweepFolder(const SweepFolder&) = delete;
  SweepFolder& operator=(const SweepFolder&) = delete;

  std::filesystem::path dir() const { return container_.path(); }
  std::filesystem::path cell(const std::string& id) const { return dir() / "cells" / id; }
  std::filesystem::path recording(const std::string& id) const { return dir() / "recordings" / id; }
  std::filesystem::path map(const std::string& id) const { return dir() / "maps" / id; }
  std::filesystem::path slurm() const { return dir() / kSlurmFolder; }
  const OutputPolicy& policy() const { return policy_; }
  // unlock lets the Slurm engine's aggregation job in while the sweep that submitted it
  // waits; lock takes the folder again.
  void lock(Lock lock);
  void unlock();

 private:
  OutputContainer container_;
  OutputPolicy policy_;
  int lock_fd_ = -1;
};

// The cell's record, once it finished (ok or failed); none while it is pending.
std::optional<sweep::CellRecord> finishedCell(const std::filesystem::path& cell_dir);

// The plan's recordings with their identities, and its cells with their ids.
struct ExpandedPlan {
  sweep::Plan plan;
  std::vector<nlohmann::json> recording_identities;
  std::vector<std::string> recording_ids;
  std::vector<sweep::Cell> cells;
  std::vector<std::string> cell_ids;
  std::vector<nlohmann::json> cell_inputs;
};
ExpandedPlan expand(sweep::Plan plan);
// The vocabulary of plans: the registration methods, simulate's options, the parameters.
sweep::PlanVocabulary vocabularyOf(const CLI::App& simulate);
// The plan the folder's plan.json holds (InputError when it is not a sweep's folder).
ExpandedPlan savedPlan(const std::filesystem::path& dir, const CLI::App& simulate);

// The cells whose record is missing or failed: what a sweep runs.
std::vector<std::size_t> pendingCells(const SweepFolder& folder, const ExpandedPlan& plan);

// Whether recording r is a simulated drive not made yet.
bool driveMissing(const SweepFolder& folder, const ExpandedPlan& plan, std::size_t r);

// The prior map a localization cell needs: a survey of its drive's town at the cell's
// map resolution, named by the hash of both, made once for every cell that uses it.
struct MapSpec {
  std::string id;
  nlohmann::json identity;  // {town, town_seed, voxel}
};

// What one cell and one simulated drive take: lidarloc's own commands as child
// processes of this one, their output in a log.
class CellCommands {
 public:
  CellCommands(const SweepFolder& folder, const ExpandedPlan& plan, const CLI::App& simulate)
      : folder_(folder), plan_(plan), simulate_(simulate) {}

  // Simulates recording r into the folder (simulate writes atomically); InputError
  // naming its log when it fails (the log is kept then).
  void simulateDrive(std::size_t r) const;
  // The map cell c needs (none: not a localization cell).
  std::optional<MapSpec> mapOf(std::size_t c) const;
  bool mapMissing(const MapSpec& map) const { return !std::filesystem::exists(folder_.map(map.id)); }
  // Surveys the map's town into the folder (map writes atomically); InputError naming
  // its log when it fails (the log is kept then).
  void buildMap(const MapSpec& map) const;
  // Runs cell c (run or localize, then eval) into its folder under a staging name and renames it
  // into place with cell.json last. A cell that fails is recorded with its error; one
  // stopped by an interrupt leaves nothing and returns none.
  std::optional<sweep::CellRecord> runCell(std::size_t c) const;

 private:
  std::filesystem::path recordingPath(std::size_t r) const;
  const SweepFolder& folder_;
  const ExpandedPlan& plan_;
  const CLI::App& simulate_;
};

// Writes a cell's record into its folder as a finished (failed) cell: for a cell whose
// task ended before it could (a Slurm task cancelled, out of time, or on a lost node).
void recordFailedCell(const SweepFolder& folder, const ExpandedPlan& plan, std::size_t c, const std::string& error);

// summary/ from the cells that finished; prints the counts.
void collect(const SweepFolder& folder, const ExpandedPlan& plan);

}  // namespace lidarloc::app::sweep_folder
