// lidarloc sweep PLAN --out DIR: every cell of an experiment plan (a recording x a method
// x a parameter set) run by the ordinary commands (simulate once per drive, run, eval),
// on this machine N cells at a time or as Slurm jobs, and the summary tables over them.
// See docs/sweep.md for the plan, the folder, the resume and the engines.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "app/sweep/slurm_engine.h"
#include "app/sweep/sweep_folder.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"
#include "pipeline/registration/parameters.h"

namespace lidarloc::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace lidarloc::sweep;
using namespace lidarloc::app::sweep_folder;

// A cell of the plan's commands needs about this much memory at most (a 120k-point
// sweep's registration with its local map, the eval); the default --jobs leaves room
// for each.
constexpr double kBytesPerCell = 1.5 * (1u << 30);

struct SweepOptions {
  std::string plan;
  std::string out;
  std::string collect;
  std::string engine = "local";
  unsigned jobs = 0;
  std::vector<std::string> slurm_options;
  bool no_wait = false;
  std::string slurm_task;  // internal: what a Slurm job of the sweep runs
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

// The cells on this machine, N at a time, as child processes of this one.
class LocalEngine {
 public:
  LocalEngine(const SweepFolder& folder, const ExpandedPlan& plan, const CLI::App& simulate, unsigned jobs)
      : folder_(folder), plan_(plan), commands_(folder, plan, simulate), jobs_(jobs) {}

  // Makes the simulated drives and the maps the pending cells need, then runs the cells.
  void run(const std::vector<std::size_t>& pending) {
    std::vector<std::size_t> drives;
    for (std::size_t c : pending) {
      const std::size_t r = plan_.cells[c].recording;
      if (driveMissing(folder_, plan_, r) && std::find(drives.begin(), drives.end(), r) == drives.end())
        drives.push_back(r);
    }
    if (!drives.empty()) {
      Progress progress("sweep: simulating", drives.size(), "drives");
      runInParallel(drives.size(), jobs_, [&](std::size_t i) {
        commands_.simulateDrive(drives[i]);
        progress.advance();
      });
    }
    std::vector<MapSpec> maps;
    for (std::size_t c : pending) {
      const auto map = commands_.mapOf(c);
      if (map && commands_.mapMissing(*map) &&
          std::none_of(maps.begin(), maps.end(), [&](const MapSpec& m) { return m.id == map->id; }))
        maps.push_back(*map);
    }
    if (!maps.empty()) {
      Progress progress("sweep: surveying", maps.size(), "maps");
      runInParallel(maps.size(), jobs_, [&](std::size_t i) {
        commands_.buildMap(maps[i]);
        progress.advance();
      });
    }
    total_ = pending.size();
    start_ = std::chrono::steady_clock::now();
    runInParallel(pending.size(), jobs_, [&](std::size_t i) {
      running_++;
      const auto record = commands_.runCell(pending[i]);
      running_--;
      if (record) report(pending[i], *record);
    });
    throwIfInterrupted();
  }

 private:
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
  CellCommands commands_;
  unsigned jobs_;
  std::mutex report_mutex_;
  std::size_t total_ = 0, done_ = 0, failed_ = 0;
  std::atomic<std::size_t> running_{0};
  std::chrono::steady_clock::time_point start_;
};

void runSweep(const SweepOptions& o, const CLI::App& simulate) {
  if (!o.slurm_task.empty()) {
    slurm_engine::runSlurmTask(o.slurm_task, normalizedOutputPath(o.out), simulate);
    return;
  }
  if (!o.collect.empty()) {
    if (!o.plan.empty() || !o.out.empty()) throw Error("--collect DIR takes no PLAN and no --out");
    const fs::path dir = normalizedOutputPath(o.collect);
    const ExpandedPlan plan = savedPlan(dir, simulate);
    const SweepFolder folder(dir, OutputPolicy{"sweep", {}, false});
    collect(folder, plan);
    return;
  }
  if (o.plan.empty() || o.out.empty()) throw Error("sweep needs a PLAN and --out DIR (or --collect DIR)");
  if (o.engine != "slurm" && (o.no_wait || !o.slurm_options.empty()))
    throw Error("--no-wait and --slurm-option are options of --engine slurm");
  const fs::path plan_file = fs::absolute(o.plan);
  const json document = readJsonOrYaml(plan_file);
  const ExpandedPlan plan = expand(planFromJson(document, plan_file, vocabularyOf(simulate)));
  OutputPolicy policy{"sweep", {plan_file}, o.force};
  for (const PlanRecording& r : plan.plan.recordings)
    if (!r.simulate.is_object()) policy.inputs.push_back(r.path);
  SweepFolder folder(normalizedOutputPath(o.out), policy);
  slurm_engine::refuseWhileJobsLive(folder);
  writeFileAtomically(folder.dir() / kPlanFile, dumpJson({{"document", document}, {"file", plan_file.string()}}));

  const std::vector<std::size_t> pending = pendingCells(folder, plan);
  if (!Progress::quiet())
    std::fprintf(stderr, "sweep: %zu cells, %zu done before, %zu to run", plan.cells.size(),
                 plan.cells.size() - pending.size(), pending.size());
  if (o.engine == "slurm") {
    if (!Progress::quiet()) std::fprintf(stderr, " on Slurm\n");
    slurm_engine::runOnSlurm(folder, plan, pending, simulate, {o.slurm_options, o.jobs, !o.no_wait});
    return;
  }
  const unsigned jobs = o.jobs ? o.jobs : defaultJobs();
  if (!Progress::quiet()) std::fprintf(stderr, ", %u at a time\n", jobs);
  LocalEngine(folder, plan, simulate, jobs).run(pending);
  collect(folder, plan);
}

}  // namespace

void registerSweepCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "sweep",
      "Run an experiment plan: every recording x method x parameter set (simulate, run, eval) on this machine or as "
      "Slurm jobs, resumable, and summary tables over the cells");
  static SweepOptions o;
  cmd->add_option("PLAN", o.plan, "Plan file, YAML or JSON: recordings, methods with parameter grids, eval");
  cmd->add_option("-o,--out", o.out,
                  "Sweep folder: cells/ (one folder per cell, named by the hash of its inputs), recordings/, "
                  "summary/; run again to resume or to extend the plan. With --engine slurm, on a filesystem every "
                  "node sees");
  cmd->add_option("--engine", o.engine,
                  "local: the cells on this machine; slurm: a job array of the cells (a task per cell, or per "
                  "chunk of cells within the cluster's MaxArraySize) and a summary job after it")
      ->check(CLI::IsMember({"local", "slurm"}));
  cmd->add_option("--jobs", o.jobs,
                  "Cells run at a time (local; default: the cores, fewer where memory is short), or tasks of the "
                  "array at a time (slurm; default: as the cluster allows)")
      ->check(CLI::Range(1u, 1024u));
  cmd->add_option("--slurm-option", o.slurm_options,
                  "An sbatch option for every job of the sweep, as sbatch takes it (--slurm-option=--partition=short "
                  "--slurm-option=--time=00:30:00); repeat for more")
      ->allow_extra_args(false);
  cmd->add_flag("--no-wait", o.no_wait,
                "slurm: return once the jobs are submitted (the summary job writes DIR/summary/ when they end)");
  cmd->add_option("--collect", o.collect, "Only write DIR/summary/ from the cells that finished");
  cmd->add_option("--slurm-task", o.slurm_task, "Internal: what a Slurm job of the sweep in --out DIR runs")
      ->check(CLI::IsMember({"drives", "cells", "collect"}))
      ->group("");
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->callback([&app] { runSweep(o, *app.get_subcommand("simulate")); });
}

}  // namespace lidarloc::app
