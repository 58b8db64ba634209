// lidarloc sweep PLAN --out DIR: every cell of an experiment plan (a recording x a method
// x a parameter set) run by the ordinary commands (simulate once per drive, run, eval)
// on this machine, N cells at a time, and the summary tables over them. See
// docs/sweep.md for the plan, the folder and the resume.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registry.h"
#include "pipeline/sweep/cells.h"
#include "pipeline/sweep/plan.h"

namespace lidarloc::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace lidarloc::sweep;

// A cell of the plan's commands needs about this much memory at most (a 120k-point
// sweep's registration with its local map, the eval); the default --jobs leaves room
// for each.
constexpr double kBytesPerCell = 1.5 * (1u << 30);
// The sweep folder's parts.
constexpr const char* kPlanFile = "plan.json";
constexpr const char* kLockFile = ".lidarloc-sweep.lock";
constexpr const char* kCellRecord = "cell.json";

struct SweepOptions {
  std::string plan;
  std::string out;
  std::string collect;
  unsigned jobs = 0;
  bool force = false;
};

std::size_t availableMemory() {
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  std::size_t kib = 0;
  std::string unit;
  while (meminfo >> key >> kib >> unit)
    if (key == "MemAvailable:") return kib * 1024;
  return 0;
}

unsigned defaultJobs() {
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t memory = availableMemory();
  if (memory == 0) return cores;
  return std::max(1u, std::min(cores, static_cast<unsigned>(static_cast<double>(memory) / kBytesPerCell)));
}

// simulate's option for a plan key: --key, or with '_' as '-'.
std::string simulateFlag(const CLI::App& simulate, const std::string& key) {
  std::string dashed = key;
  std::replace(dashed.begin(), dashed.end(), '_', '-');
  for (const std::string& flag : {"--" + key, "--" + dashed})
    if (simulate.get_option_no_throw(flag)) return flag;
  return {};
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

// A file the sweep wrote into its folder, read without noting it as an input of this
// command: the folder and its cells are written again.
json readSweepFile(const fs::path& file) {
  if (!fs::is_regular_file(file) || fs::file_size(file) > kConfigTextBytes)
    throw InputError(file, "not a sweep's file (missing, not a regular file, or too large)");
  std::ifstream in(file, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parseJsonText(text, file);
}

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
constexpr const char* kSweepEntries[] = {kPlanFile, kLockFile, "cells", "recordings", "summary"};

class SweepFolder {
 public:
  SweepFolder(const fs::path& dir, const OutputPolicy& policy) : container_(dir, policy), policy_(policy) {
    if (!isSweepFolder(container_.path()))
      for (const char* name : kSweepEntries)
        if (fs::exists(fs::symlink_status(container_.path() / name)))
          throw Error("refusing to write the sweep into " + container_.path().string() + ": it holds " + name +
                      ", which no lidarloc sweep wrote (give a new or empty folder)");
    const fs::path lock = container_.path() / kLockFile;
    lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0) throw Error(lock.string() + ": cannot be created: " + std::strerror(errno));
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0)
      throw Error(dir.string() + ": another lidarloc sweep is running in it (wait for it, or give another --out)");
    container_.keep();
  }
  ~SweepFolder() { ::close(lock_fd_); }
  SweepFolder(const SweepFolder&) = delete;
  SweepFolder& operator=(const SweepFolder&) = delete;

  fs::path dir() const { return container_.path(); }
  fs::path cell(const std::string& id) const { return dir() / "cells" / id; }
  fs::path recording(const std::string& id) const { return dir() / "recordings" / id; }
  const OutputPolicy& policy() const { return policy_; }

 private:
  OutputContainer container_;
  OutputPolicy policy_;
  int lock_fd_ = -1;
};

std::optional<CellRecord> finishedCell(const fs::path& cell_dir) {
  const fs::path file = cell_dir / kCellRecord;
  if (!fs::exists(file)) return std::nullopt;
  return cellRecordFromJson(readSweepFile(file), file);
}

// The plan's recordings with their identities, and its cells with their ids.
struct ExpandedPlan {
  Plan plan;
  std::vector<json> recording_identities;
  std::vector<std::string> recording_ids;
  std::vector<Cell> cells;
  std::vector<std::string> cell_ids;
  std::vector<json> cell_inputs;
};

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

// Runs job(i) for i in [0, count) on `threads` threads; takes no new one once
// interrupted or once a job threw (the first error is rethrown).
void runInParallel(std::size_t count, unsigned threads, const std::function<void(std::size_t)>& job) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::vector<std::thread> pool;
  std::mutex error_mutex;
  std::exception_ptr error;
  for (unsigned t = 0; t < std::min<std::size_t>(threads, count); ++t)
    pool.emplace_back([&] {
      for (std::size_t i; !interruptRequested() && !failed && (i = next++) < count;) {
        try {
          job(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (!error) error = std::current_exception();
          failed = true;
        }
      }
    });
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

class LocalEngine {
 public:
  LocalEngine(const SweepFolder& folder, const ExpandedPlan& plan, const CLI::App& simulate, unsigned jobs)
      : folder_(folder), plan_(plan), simulate_(simulate), jobs_(jobs) {}

  // Makes the simulated drives the pending cells need, then runs the cells.
  void run(const std::vector<std::size_t>& pending) {
    std::vector<std::size_t> drives;
    for (std::size_t c : pending) {
      const std::size_t r = plan_.cells[c].recording;
      if (plan_.plan.recordings[r].simulate.is_object() && !fs::exists(folder_.recording(plan_.recording_ids[r])) &&
          std::find(drives.begin(), drives.end(), r) == drives.end())
        drives.push_back(r);
    }
    if (!drives.empty()) {
      Progress progress("sweep: simulating", drives.size(), "drives");
      runInParallel(drives.size(), jobs_, [&](std::size_t i) {
        simulateDrive(drives[i]);
        progress.advance();
      });
    }
    total_ = pending.size();
    start_ = std::chrono::steady_clock::now();
    runInParallel(pending.size(), jobs_, [&](std::size_t i) { runCell(pending[i]); });
    throwIfInterrupted();
  }

  std::size_t failed() const { return failed_; }

 private:
  fs::path recordingPath(std::size_t r) const {
    const PlanRecording& recording = plan_.plan.recordings[r];
    return recording.simulate.is_object() ? folder_.recording(plan_.recording_ids[r]) : recording.path;
  }

  void simulateDrive(std::size_t r) {
    const fs::path target = folder_.recording(plan_.recording_ids[r]);
    fs::create_directories(target.parent_path());
    const fs::path log = target.parent_path() / (plan_.recording_ids[r] + ".log");
    fs::remove(log);
    // simulate writes its --out atomically: a drive killed mid-way leaves nothing there.
    if (runCommand(simulateArgs(simulate_, plan_.plan.recordings[r].simulate, target), log) != 0) {
      throwIfInterrupted();
      throw InputError(log, "simulating '" + plan_.plan.recordings[r].label + "' failed: " + lastLine(log));
    }
    fs::remove(log);
  }

  void runCell(std::size_t c) {
    const Cell& cell = plan_.cells[c];
    const PlanMethod& method = plan_.plan.methods[cell.method];
    const fs::path recording = recordingPath(cell.recording);
    fs::create_directories(folder_.cell(plan_.cell_ids[c]).parent_path());
    AtomicDirectory out(folder_.cell(plan_.cell_ids[c]), folder_.policy());
    const fs::path log = out.path() / "log.txt";
    const auto begin = std::chrono::steady_clock::now();
    running_++;
    std::vector<std::string> run = {
        "run", recording.string(), "--method", method.name, "--out", (out.path() / "results").string()};
    for (const auto& [name, value] : method.parameters.items()) {
      run.push_back("--set");
      run.push_back(method.name + "." + name + "=" + valueText(value));
    }
    std::vector<std::string> eval = {
        "eval",  (out.path() / "results").string(), "--gt", recording.string(), "--align", plan_.plan.eval.align,
        "--out", (out.path() / "eval").string()};
    if (!plan_.plan.eval.segments.empty()) {
      std::string lengths;
      for (double s : plan_.plan.eval.segments) lengths += (lengths.empty() ? "" : ",") + valueText(json(s));
      eval.push_back("--segments");
      eval.push_back(lengths);
    }
    CellRecord record;
    record.id = plan_.cell_ids[c];
    record.inputs = plan_.cell_inputs[c];
    record.ok = runCommand(run, log) == 0 && runCommand(eval, log) == 0;
    running_--;
    // A cell stopped by the interrupt is not a result: nothing of it is kept.
    if (interruptRequested()) return;
    if (record.ok)
      record.metrics = readCellMetrics(out.path() / "eval" / "metrics.json");
    else
      record.error = lastLine(log);
    record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    writeFileAtomically(out.path() / kCellRecord, dumpJson(toJson(record)));
    out.commit();
    report(c, record);
  }

  void report(std::size_t c, const CellRecord& record) {
    std::lock_guard<std::mutex> lock(report_mutex_);
    ++done_;
    if (!record.ok) ++failed_;
    if (Progress::quiet()) return;
    const PlanRecording& recording = plan_.plan.recordings[plan_.cells[c].recording];
    const PlanMethod& method = plan_.plan.methods[plan_.cells[c].method];
    if (!record.ok)
      std::fprintf(stderr, "sweep: cell %s (%s, %s) failed: %s\n", record.id.c_str(), recording.label.c_str(),
                   method.name.c_str(), record.error.c_str());
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double eta = done_ ? elapsed / static_cast<double>(done_) * static_cast<double>(total_ - done_) : 0.0;
    std::fprintf(stderr, "sweep: %zu/%zu cells done, %zu failed, %zu running, ETA %.0f s\n", done_, total_, failed_,
                 static_cast<std::size_t>(running_), eta);
  }

  const SweepFolder& folder_;
  const ExpandedPlan& plan_;
  const CLI::App& simulate_;
  unsigned jobs_;
  std::mutex report_mutex_;
  std::size_t total_ = 0, done_ = 0, failed_ = 0;
  std::atomic<std::size_t> running_{0};
  std::chrono::steady_clock::time_point start_;
};

// summary/ from the cells that finished.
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
  writeSummaryTables(summary.path(), plan.plan, rows);
  summary.commit();
  std::printf("%zu cells: %zu ok, %zu failed, %zu not run; summary in %s\n", rows.size(), ok, failed,
              rows.size() - ok - failed, (folder.dir() / "summary").c_str());
}

void runSweep(const SweepOptions& o, const CLI::App& simulate) {
  const PlanVocabulary vocabulary = vocabularyOf(simulate);
  if (!o.collect.empty()) {
    if (!o.plan.empty() || !o.out.empty()) throw Error("--collect DIR takes no PLAN and no --out");
    const fs::path dir = normalizedOutputPath(o.collect);
    const fs::path plan_file = dir / kPlanFile;
    if (!fs::exists(plan_file)) throw InputError(dir, "not a sweep folder (no " + std::string(kPlanFile) + ")");
    const json saved = readSweepFile(plan_file);
    const ExpandedPlan plan =
        expand(planFromJson(saved.at("document"), saved.at("file").get<std::string>(), vocabulary));
    const SweepFolder folder(dir, OutputPolicy{"sweep", {}, false});
    collect(folder, plan);
    return;
  }
  if (o.plan.empty() || o.out.empty()) throw Error("sweep needs a PLAN and --out DIR (or --collect DIR)");
  const fs::path plan_file = fs::absolute(o.plan);
  const json document = readJsonOrYaml(plan_file);
  const ExpandedPlan plan = expand(planFromJson(document, plan_file, vocabulary));
  OutputPolicy policy{"sweep", {plan_file}, o.force};
  for (const PlanRecording& r : plan.plan.recordings)
    if (!r.simulate.is_object()) policy.inputs.push_back(r.path);
  const SweepFolder folder(normalizedOutputPath(o.out), policy);
  writeFileAtomically(folder.dir() / kPlanFile, dumpJson({{"document", document}, {"file", plan_file.string()}}));

  std::vector<std::size_t> pending;
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    const auto record = finishedCell(folder.cell(plan.cell_ids[c]));
    if (!record || !record->ok) pending.push_back(c);
  }
  const unsigned jobs = o.jobs ? o.jobs : defaultJobs();
  if (!Progress::quiet())
    std::fprintf(stderr, "sweep: %zu cells, %zu done before, %zu to run, %u at a time\n", plan.cells.size(),
                 plan.cells.size() - pending.size(), pending.size(), jobs);
  LocalEngine engine(folder, plan, simulate, jobs);
  engine.run(pending);
  collect(folder, plan);
}

}  // namespace

void registerSweepCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "sweep",
      "Run an experiment plan: every recording x method x parameter set (simulate, run, eval), resumable, and "
      "summary tables over the cells");
  static SweepOptions o;
  cmd->add_option("PLAN", o.plan, "Plan file, YAML or JSON: recordings, methods with parameter grids, eval");
  cmd->add_option("-o,--out", o.out,
                  "Sweep folder: cells/ (one folder per cell, named by the hash of its inputs), recordings/, "
                  "summary/; run again to resume or to extend the plan");
  cmd->add_option("--jobs", o.jobs, "Cells run at a time (default: the cores, fewer where memory is short)")
      ->check(CLI::Range(1u, 1024u));
  cmd->add_option("--collect", o.collect, "Only write DIR/summary/ from the cells that finished");
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->callback([&app] { runSweep(o, *app.get_subcommand("simulate")); });
}

}  // namespace lidarloc::app
