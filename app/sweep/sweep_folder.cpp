#include "app/sweep/sweep_folder.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "app/commands.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registry.h"

namespace lidarloc::app::sweep_folder {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace lidarloc::sweep;

// Whether the folder is one a sweep made: its marker names the command.
bool isSweepFolder(const fs::path& dir) {
  const fs::path marker = dir / kOutputMarker;
  if (!fs::is_regular_file(marker)) return false;
  try {
    return readSweepFile(marker).value("command", "") == "sweep";
  } catch (const Error&) {
    return false;
  }
}

// The sweep's own names in its folder: never written over in a folder of someone else's.
constexpr const char* kSweepEntries[] = {kPlanFile, kLockFile, "cells", "recordings", "maps", "summary", kSlurmFolder};

// simulate's option for a plan key: --key, or with '_' as '-'.
std::string simulateFlag(const CLI::App& simulate, const std::string& key) {
  std::string dashed = key;
  std::replace(dashed.begin(), dashed.end(), '_', '-');
  for (const std::string& flag : {"--" + key, "--" + dashed})
    if (simulate.get_option_no_throw(flag)) return flag;
  return {};
}

std::vector<std::string> simulateArgs(const CLI::App& simulate, const json& options, const fs::path& out) {
  std::vector<std::string> args = {"simulate", "--out", out.string()};
  for (const auto& [key, value] : options.items()) {
    const std::string flag = simulateFlag(simulate, key);
    if (value.is_boolean()) {
      if (value.get<bool>()) args.push_back(flag);
      continue;
    }
    args.push_back(flag);
    args.push_back(valueText(value));
  }
  return args;
}

// One of lidarloc's own commands as a child process (this executable), its output
// appended to `log`; its exit status, or -1 when it died of a signal.
int runCommand(const std::vector<std::string>& args, const fs::path& log) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot locate the lidarloc executable (/proc/self/exe): " + ec.message());
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(log.string() + ": cannot be written: " + std::strerror(errno));
  std::vector<std::string> argv_text = {self.string(), "--quiet"};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    throw Error(std::string("cannot start a cell's command: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    ::execv(self.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The last line a failed command wrote (its error), without lidarloc's prefix.
std::string lastLine(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  const std::string prefix = "lidarloc: error: ";
  if (last.rfind(prefix, 0) == 0) last = last.substr(prefix.size());
  return last.empty() ? "failed without a message (see " + log.string() + ")" : last;
}

fs::path driveLog(const SweepFolder& folder, const std::string& recording_id) {
  return folder.recording(recording_id).parent_path() / (recording_id + ".log");
}

void writeCellRecord(AtomicDirectory& out, const CellRecord& record) {
  writeFileAtomically(out.path() / kCellRecord, dumpJson(toJson(record)));
  out.commit();
}

}  // namespace

json readSweepFile(const fs::path& file) {
  if (!fs::is_regular_file(file) || fs::file_size(file) > kConfigTextBytes)
    throw InputError(file, "not a sweep's file (missing, not a regular file, or too large)");
  std::ifstream in(file, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parseJsonText(text, file);
}

SweepFolder::SweepFolder(const fs::path& dir, const OutputPolicy& policy, Lock lock)
    : container_(dir, policy), policy_(policy) {
  if (!isSweepFolder(container_.path()))
    for (const char* name : kSweepEntries)
      if (fs::exists(fs::symlink_status(container_.path() / name)))
        throw Error("refusing to write the sweep into " + container_.path().string() + ": it holds " + name +
                    ", which no lidarloc sweep wrote (give a new or empty folder)");
  if (lock != Lock::kNone) this->lock(lock);
  container_.keep();
}

void SweepFolder::lock(Lock lock) {
  const fs::path lock_file = container_.path() / kLockFile;
  lock_fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) throw Error(lock_file.string() + ": cannot be created: " + std::strerror(errno));
  const int how = lock == Lock::kWaitIfHeld ? LOCK_EX : LOCK_EX | LOCK_NB;
  int locked;
  while ((locked = ::flock(lock_fd_, how)) != 0 && errno == EINTR && !interruptRequested()) {
  }
  if (locked != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throwIfInterrupted();
    throw Error(dir().string() + ": another lidarloc sweep is running in it (wait for it, or give another --out)");
  }
}

SweepFolder::~SweepFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

void SweepFolder::unlock() {
  ::close(lock_fd_);
  lock_fd_ = -1;
}

std::optional<CellRecord> finishedCell(const fs::path& cell_dir) {
  const fs::path file = cell_dir / kCellRecord;
  if (!fs::exists(file)) return std::nullopt;
  return cellRecordFromJson(readSweepFile(file), file);
}

ExpandedPlan expand(Plan plan) {
  ExpandedPlan e;
  for (const PlanRecording& r : plan.recordings) {
    e.recording_identities.push_back(recordingIdentity(r));
    e.recording_ids.push_back(hashOf(e.recording_identities.back()));
  }
  e.cells = cellsOf(plan);
  for (const Cell& c : e.cells) {
    e.cell_inputs.push_back(cellInputs(plan, c, e.recording_identities[c.recording]));
    e.cell_ids.push_back(hashOf(e.cell_inputs.back()));
  }
  e.plan = std::move(plan);
  return e;
}

PlanVocabulary vocabularyOf(const CLI::App& simulate) {
  PlanVocabulary v;
  v.methods = registrationMethods();
  v.simulate_option = [&simulate](const std::string& key) { return !simulateFlag(simulate, key).empty(); };
  v.check_parameters = [](const std::string& method, const json& parameters) {
    ParameterDefaults::builtin().merged(method, parameters);
  };
  return v;
}

ExpandedPlan savedPlan(const fs::path& dir, const CLI::App& simulate) {
  const fs::path plan_file = dir / kPlanFile;
  if (!fs::exists(plan_file)) throw InputError(dir, "not a sweep folder (no " + std::string(kPlanFile) + ")");
  const json saved = readSweepFile(plan_file);
  return expand(planFromJson(saved.at("document"), saved.at("file").get<std::string>(), vocabularyOf(simulate)));
}

std::vector<std::size_t> pendingCells(const SweepFolder& folder, const ExpandedPlan& plan) {
  std::vector<std::size_t> pending;
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    const auto record = finishedCell(folder.cell(plan.cell_ids[c]));
    if (!record || !record->ok) pending.push_back(c);
  }
  return pending;
}

fs::path CellCommands::recordingPath(std::size_t r) const {
  const PlanRecording& recording = plan_.plan.recordings[r];
  return recording.simulate.is_object() ? folder_.recording(plan_.recording_ids[r]) : recording.path;
}

bool driveMissing(const SweepFolder& folder, const ExpandedPlan& plan, std::size_t r) {
  return plan.plan.recordings[r].simulate.is_object() && !fs::exists(folder.recording(plan.recording_ids[r]));
}

void CellCommands::simulateDrive(std::size_t r) const {
  const fs::path target = folder_.recording(plan_.recording_ids[r]);
  fs::create_directories(target.parent_path());
  const fs::path log = driveLog(folder_, plan_.recording_ids[r]);
  fs::remove(log);
  // simulate writes its --out atomically: a drive killed mid-way leaves nothing there.
  if (runCommand(simulateArgs(simulate_, plan_.plan.recordings[r].simulate, target), log) != 0) {
    throwIfInterrupted();
    throw InputError(log, "simulating '" + plan_.plan.recordings[r].label + "' failed: " + lastLine(log));
  }
  fs::remove(log);
}

std::optional<MapSpec> CellCommands::mapOf(std::size_t c) const {
  const Cell& cell = plan_.cells[c];
  const PlanMethod& method = plan_.plan.methods[cell.method];
  if (method.name != kLocalizeMethod) return std::nullopt;
  const json& drive = plan_.plan.recordings[cell.recording].simulate;
  json identity = {
      {"town", drive.contains("town") ? drive["town"] : json(simulate_.get_option("--town")->get_default_str())},
      {"town_seed", drive.value("town_seed", json(nullptr))},
      {"voxel", method.parameters.value(kLocalizeMapVoxel, json(nullptr))}};
  return MapSpec{hashOf(identity), identity};
}

void CellCommands::buildMap(const MapSpec& map) const {
  const fs::path target = folder_.map(map.id);
  fs::create_directories(target.parent_path());
  const fs::path log = target.parent_path() / (map.id + ".log");
  fs::remove(log);
  std::vector<std::string> args = {"map", "--town", valueText(map.identity["town"]), "--out", target.string()};
  if (!map.identity["town_seed"].is_null())
    args.insert(args.end(), {"--town-seed", valueText(map.identity["town_seed"])});
  if (!map.identity["voxel"].is_null()) args.insert(args.end(), {"--voxel", valueText(map.identity["voxel"])});
  if (runCommand(args, log) != 0) {
    throwIfInterrupted();
    throw InputError(log, "surveying the map of " + valueText(map.identity["town"]) + " failed: " + lastLine(log));
  }
  fs::remove(log);
}

namespace {

// The command of a cell: `run` with the method's parameters, or `localize` in its map.
std::vector<std::string> cellCommand(const PlanMethod& method, const fs::path& recording, const fs::path& results,
                                     const fs::path& map) {
  const bool localize = method.name == kLocalizeMethod;
  std::vector<std::string> args =
      localize
          ? std::vector<std::string>{"localize", recording.string(), "--map", map.string(), "--out", results.string()}
          : std::vector<std::string>{"run", recording.string(), "--method", method.name, "--out", results.string()};
  for (const auto& [name, value] : method.parameters.items()) {
    if (localize && name == kLocalizeMapVoxel) continue;
    if (localize && name == kLocalizeInit) {
      args.insert(args.end(), {"--init", valueText(value)});
      continue;
    }
    args.push_back("--set");
    args.push_back(method.name + "." + name + "=" + valueText(value));
  }
  return args;
}

}  // namespace

std::optional<CellRecord> CellCommands::runCell(std::size_t c) const {
  const Cell& cell = plan_.cells[c];
  const PlanMethod& method = plan_.plan.methods[cell.method];
  const fs::path recording = recordingPath(cell.recording);
  const std::optional<MapSpec> map = mapOf(c);
  fs::create_directories(folder_.cell(plan_.cell_ids[c]).parent_path());
  AtomicDirectory out(folder_.cell(plan_.cell_ids[c]), folder_.policy());
  const fs::path log = out.path() / "log.txt";
  const auto begin = std::chrono::steady_clock::now();
  CellRecord record;
  record.id = plan_.cell_ids[c];
  record.inputs = plan_.cell_inputs[c];
  if (driveMissing(folder_, plan_, cell.recording)) {
    const fs::path drive_log = driveLog(folder_, plan_.recording_ids[cell.recording]);
    record.error = "its simulated drive was not made" +
                   (fs::exists(drive_log) ? ": " + lastLine(drive_log) + " (" + drive_log.string() + ")" : "");
    writeCellRecord(out, record);
    return record;
  }
  if (map && mapMissing(*map)) {
    const fs::path map_log = folder_.map(map->id).parent_path() / (map->id + ".log");
    record.error =
        "its map was not made" + (fs::exists(map_log) ? ": " + lastLine(map_log) + " (" + map_log.string() + ")" : "");
    writeCellRecord(out, record);
    return record;
  }
  const std::vector<std::string> run =
      cellCommand(method, recording, out.path() / "results", map ? folder_.map(map->id) : fs::path());
  // A localization is in the map's frame, which is the simulated drive's: no alignment.
  std::vector<std::string> eval = {
      "eval",    (out.path() / "results").string(),    "--gt",  recording.string(),
      "--align", map ? "none" : plan_.plan.eval.align, "--out", (out.path() / "eval").string()};
  if (!plan_.plan.eval.segments.empty()) {
    std::string lengths;
    for (double s : plan_.plan.eval.segments) lengths += (lengths.empty() ? "" : ",") + valueText(json(s));
    eval.push_back("--segments");
    eval.push_back(lengths);
  }
  record.ok = runCommand(run, log) == 0 && runCommand(eval, log) == 0;
  // A cell stopped by the interrupt is not a result: nothing of it is kept.
  if (interruptRequested()) return std::nullopt;
  if (record.ok)
    record.metrics = readCellMetrics(out.path() / "eval" / "metrics.json");
  else
    record.error = lastLine(log);
  record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  writeCellRecord(out, record);
  return record;
}

void recordFailedCell(const SweepFolder& folder, const ExpandedPlan& plan, std::size_t c, const std::string& error) {
  fs::create_directories(folder.cell(plan.cell_ids[c]).parent_path());
  AtomicDirectory out(folder.cell(plan.cell_ids[c]), folder.policy());
  CellRecord record;
  record.id = plan.cell_ids[c];
  record.inputs = plan.cell_inputs[c];
  record.error = error;
  writeCellRecord(out, record);
}

void collect(const SweepFolder& folder, const ExpandedPlan& plan) {
  std::vector<SummaryRow> rows;
  std::size_t ok = 0, failed = 0;
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    SummaryRow row{&plan.plan.recordings[plan.cells[c].recording], &plan.plan.methods[plan.cells[c].method],
                   plan.cell_ids[c], finishedCell(folder.cell(plan.cell_ids[c]))};
    if (row.record) (row.record->ok ? ok : failed)++;
    rows.push_back(std::move(row));
  }
  AtomicDirectory summary(folder.dir() / "summary", folder.policy());
  std::vector<SummaryFigure> figures;
  std::string figures_note = "No cell has finished with metrics yet: no figures.";
  if (ok > 0) {
    // The figures need the rendering layer: lidarloc-full's `render --sweep`.
    const fs::path log = summary.path() / "figures.log";
    if (runCommand({"render", "--sweep", folder.dir().string(), "--out", (summary.path() / "figures").string()}, log) ==
        0) {
      for (const json& f : readSweepFile(summary.path() / "figures" / "figures.json"))
        figures.push_back({f.at("file").get<std::string>(), f.at("caption").get<std::string>()});
      figures_note.clear();
      fs::remove(log);
    } else {
      throwIfInterrupted();
      figures_note = "The figures could not be rendered: " + lastLine(log) + " (see figures.log).";
      std::fprintf(stderr, "sweep: warning: %s\n", figures_note.c_str());
    }
  }
  writeSummaryTables(summary.path(), plan.plan, rows, figures, figures_note);
  summary.commit();
  std::printf("%zu cells: %zu ok, %zu failed, %zu not run; summary in %s\n", rows.size(), ok, failed,
              rows.size() - ok - failed, (folder.dir() / "summary").c_str());
}

}  // namespace lidarloc::app::sweep_folder
