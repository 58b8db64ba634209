#include "app/sweep/slurm_engine.h"

#include <fcntl.h>
#include <sys/statfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"

namespace lidarloc::app::slurm_engine {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace lidarloc::app::sweep_folder;

// The engine's files in DIR/slurm/: what each array task runs (written before the jobs
// are submitted), the jobs' ids (written as each is submitted), the job scripts and logs.
constexpr const char* kSubmission = "submission.json";
constexpr const char* kJobs = "jobs.json";
// Slurm's own default, where scontrol cannot say.
constexpr std::size_t kDefaultMaxArraySize = 1001;

struct ProgramResult {
  int status = 0;  // exit status; 127 when it could not be started, -1 when a signal ended it
  std::string out;
  std::string err;
};

std::string readAll(int fd) {
  std::string text;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fd, buffer, sizeof buffer)) != 0;) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    text.append(buffer, static_cast<std::size_t>(n));
  }
  return text;
}

// A program from PATH (sbatch, squeue, ...), its standard output and error captured.
ProgramResult runProgram(const std::vector<std::string>& args) {
  int out_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0)
    throw Error(std::string("cannot run ") + args[0] + ": " + std::strerror(errno));
  std::FILE* err_file = std::tmpfile();
  if (!err_file) throw Error(std::string("cannot run ") + args[0] + ": " + std::strerror(errno));
  std::vector<std::string> argv_text = args;
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw Error(std::string("cannot run ") + args[0] + ": " + std::strerror(errno));
  if (pid == 0) {
    ::dup2(out_pipe[1], STDOUT_FILENO);
    ::dup2(::fileno(err_file), STDERR_FILENO);
    ::execvp(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  ProgramResult result;
  result.out = readAll(out_pipe[0]);
  ::close(out_pipe[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::rewind(err_file);
  result.err = readAll(::fileno(err_file));
  std::fclose(err_file);
  return result;
}

std::string trimmed(std::string text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  return text;
}

// A Slurm command's output, or an Error naming it and what it said.
std::string slurmCommand(const std::vector<std::string>& args) {
  const ProgramResult r = runProgram(args);
  if (r.status == 127 && r.out.empty() && r.err.empty())
    throw Error(args[0] +
                " not found: the Slurm engine needs Slurm's commands (sbatch, squeue, scontrol, scancel) "
                "on the PATH");
  if (r.status != 0) throw Error(args[0] + " failed: " + trimmed(r.err.empty() ? r.out : r.err));
  return r.out;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!trimmed(line).empty()) out.push_back(trimmed(line));
  return out;
}

std::string joined(const std::vector<std::string>& items, const char* separator) {
  std::string text;
  for (const std::string& item : items) text += (text.empty() ? "" : separator) + item;
  return text;
}

// The entries (an array's tasks one by one) of these jobs that are still queued or
// running, with their state: "12_3 RUNNING". squeue forgets a job some minutes after it
// ended, and without accounting nothing else remembers it: a job it does not know has
// ended.
std::vector<std::pair<std::string, std::string>> liveEntries(const std::vector<std::string>& jobs,
                                                             bool every_state = false) {
  std::vector<std::string> args = {"squeue", "--noheader", "--array", "--format=%i %T", "--jobs=" + joined(jobs, ",")};
  if (every_state) args.push_back("--states=all");
  const ProgramResult r = runProgram(args);
  if (r.status == 127 && r.out.empty() && r.err.empty())
    throw Error("squeue not found: the sweep cannot tell whether the Slurm jobs " + joined(jobs, ", ") +
                " of this folder have ended (run it where Slurm's commands are)");
  if (r.status != 0) {
    if (r.err.find("Invalid job id") != std::string::npos) return {};
    throw Error("squeue failed: " + trimmed(r.err));
  }
  std::vector<std::pair<std::string, std::string>> entries;
  for (const std::string& line : lines(r.out)) {
    const std::size_t space = line.find(' ');
    if (space != std::string::npos) entries.emplace_back(line.substr(0, space), line.substr(space + 1));
  }
  return entries;
}

// The jobs' ids in the order they run: drives, cells, the summary.
std::vector<std::string> jobIds(const json& jobs) {
  std::vector<std::string> ids;
  for (const char* kind : {"drives", "cells", "collect"})
    if (jobs.contains(kind)) ids.push_back(jobs[kind].get<std::string>());
  return ids;
}

json readJobs(const SweepFolder& folder) {
  const fs::path file = folder.slurm() / kJobs;
  return fs::exists(file) ? readSweepFile(file) : json::object();
}

std::size_t maxArraySize() {
  try {
    for (const std::string& line : lines(slurmCommand({"scontrol", "show", "config"}))) {
      if (line.rfind("MaxArraySize", 0) != 0) continue;
      const std::size_t equals = line.find('=');
      if (equals != std::string::npos) return std::max<std::size_t>(1, std::stoul(line.substr(equals + 1)));
    }
  } catch (const std::exception&) {
  }
  return kDefaultMaxArraySize;
}

// count items in at most max_tasks tasks of consecutive items, as even as can be.
std::vector<std::vector<std::size_t>> chunks(const std::vector<std::size_t>& items, std::size_t max_tasks) {
  const std::size_t per_task = (items.size() + max_tasks - 1) / max_tasks;
  std::vector<std::vector<std::size_t>> tasks;
  for (std::size_t i = 0; i < items.size(); i += per_task)
    tasks.emplace_back(items.begin() + static_cast<std::ptrdiff_t>(i),
                       items.begin() + static_cast<std::ptrdiff_t>(std::min(items.size(), i + per_task)));
  return tasks;
}

std::string shellQuoted(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

fs::path jobScript(const SweepFolder& folder, const std::string& kind) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot locate the lidarloc executable (/proc/self/exe): " + ec.message());
  const fs::path script = folder.slurm() / (kind + ".sh");
  writeFileAtomically(script, "#!/bin/sh\n# The " + kind +
                                  " job of a lidarloc sweep (written by lidarloc sweep --engine slurm).\nexec " +
                                  shellQuoted(self.string()) + " sweep --slurm-task " + kind + " --out " +
                                  shellQuoted(folder.dir().string()) + "\n");
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return script;
}

// Submits the sweep's job of this kind; its id.
std::string submit(const SweepFolder& folder, const std::string& kind, std::size_t array_tasks,
                   const std::string& after, const SlurmOptions& options) {
  const fs::path logs = folder.slurm() / "logs";
  fs::create_directories(logs);
  // The jobs work beside the folder (seen wherever it is seen): never in it, which
  // the commands refuse to write.
  std::vector<std::string> args = {"sbatch", "--parsable", "--job-name=lidarloc-sweep-" + kind,
                                   "--chdir=" + folder.dir().parent_path().string()};
  if (array_tasks > 0) {
    std::string range = "--array=0-" + std::to_string(array_tasks - 1);
    if (options.max_running > 0) range += "%" + std::to_string(options.max_running);
    args.push_back(range);
    args.push_back("--output=" + (logs / (kind + "-%A_%a.log")).string());
  } else {
    args.push_back("--output=" + (logs / (kind + "-%j.log")).string());
  }
  if (!after.empty()) args.push_back("--dependency=afterany:" + after);
  args.insert(args.end(), options.sbatch_options.begin(), options.sbatch_options.end());
  args.push_back(jobScript(folder, kind).string());
  const std::vector<std::string> out = lines(slurmCommand(args));
  if (out.empty()) throw Error("sbatch printed no job id for the sweep's " + kind + " job");
  return out.back().substr(0, out.back().find(';'));  // --parsable: "id" or "id;cluster"
}

// Warns where DIR is on a filesystem of this machine's own and the cluster has other
// nodes: their tasks would not see it.
void warnIfFolderIsLocal(const fs::path& dir) {
  struct statfs fs_info {};
  if (::statfs(dir.c_str(), &fs_info) != 0) return;
  static const std::map<long, const char*> kLocal = {{0xEF53, "ext4"},        {0x58465342, "xfs"},
                                                     {0x9123683E, "btrfs"},   {0x01021994, "tmpfs"},
                                                     {0x794c7630, "overlay"}, {0xF2F52010, "f2fs"}};
  const auto local = kLocal.find(static_cast<long>(fs_info.f_type));
  if (local == kLocal.end()) return;
  std::set<std::string> others;
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  const std::string self = std::string(host).substr(0, std::string(host).find('.'));
  try {
    for (const std::string& node : lines(slurmCommand({"sinfo", "--noheader", "--Node", "--format=%N"})))
      if (node != self) others.insert(node);
  } catch (const Error&) {
    return;
  }
  if (!others.empty())
    std::fprintf(stderr,
                 "sweep: warning: %s is on a local filesystem (%s) of %s, and the cluster has other nodes (%s): "
                 "their tasks fail unless they see the same folder\n",
                 dir.c_str(), local->second, self.c_str(), others.begin()->c_str());
}

// Whether cell c's record was written for this submission (not left from an earlier one).
bool finishedSince(const SweepFolder& folder, const ExpandedPlan& plan, std::size_t c, fs::file_time_type since) {
  const fs::path file = folder.cell(plan.cell_ids[c]) / kCellRecord;
  std::error_code ec;
  const auto written = fs::last_write_time(file, ec);
  return !ec && written >= since;
}

struct Submission {
  json document;
  fs::file_time_type written;
  // The submitted cells of each task of the cells array, by their index in the plan,
  // checked against the plan as it is now.
  std::vector<std::vector<std::size_t>> cell_tasks;
};

Submission readSubmission(const SweepFolder& folder, const ExpandedPlan& plan) {
  const fs::path file = folder.slurm() / kSubmission;
  if (!fs::exists(file))
    throw InputError(folder.dir(), "this node does not see the sweep's Slurm submission (" + file.string() +
                                       "): the sweep folder must be on a filesystem every node of the cluster sees");
  Submission s{readSweepFile(file), fs::last_write_time(file), {}};
  for (const json& task : s.document.at("cells")) {
    std::vector<std::size_t> cells;
    for (const json& entry : task) {
      const std::size_t c = entry.at("cell").get<std::size_t>();
      if (c >= plan.cells.size() || plan.cell_ids[c] != entry.at("id").get<std::string>())
        throw InputError(file, "the plan's cells changed since it was submitted (cell " +
                                   entry.at("id").get<std::string>() +
                                   "): a recording's files changed; run the sweep again");
      cells.push_back(c);
    }
    s.cell_tasks.push_back(std::move(cells));
  }
  return s;
}

// After the jobs: every submitted cell its task left without a record is recorded as
// failed, with the task's state and log; then the summary.
void finish(const SweepFolder& folder, const ExpandedPlan& plan) {
  const Submission submission = readSubmission(folder, plan);
  const json jobs = readJobs(folder);
  const std::string cells_job = jobs.value("cells", "");
  std::map<std::string, std::string> states;
  if (!cells_job.empty()) try {
      for (const auto& [entry, state] : liveEntries({cells_job}, true)) states[entry] = state;
    } catch (const Error&) {
    }
  for (std::size_t task = 0; task < submission.cell_tasks.size(); ++task)
    for (std::size_t c : submission.cell_tasks[task]) {
      if (finishedSince(folder, plan, c, submission.written)) continue;
      const std::string entry = cells_job + "_" + std::to_string(task);
      const auto state = states.find(entry);
      const std::string how = state != states.end() ? state->second : "cancelled, out of time, or its node lost";
      recordFailedCell(folder, plan, c,
                       "its Slurm task " + entry + " ended before the cell finished (" + how + "; see " +
                           (folder.slurm() / "logs" / ("cells-" + entry + ".log")).string() + ")");
    }
  collect(folder, plan);
}

void writeJobs(const SweepFolder& folder, const json& jobs) {
  writeFileAtomically(folder.slurm() / kJobs, dumpJson(jobs));
}

// Shows the cells' progress on stderr until no job of the sweep is queued or running.
void waitForJobs(const SweepFolder& folder, const ExpandedPlan& plan, const Submission& submission, const json& jobs) {
  const std::vector<std::string> ids = jobIds(jobs);
  const std::string cells_prefix = jobs.at("cells").get<std::string>() + "_";
  std::size_t total = 0;
  for (const auto& task : submission.cell_tasks) total += task.size();
  std::set<std::size_t> finished;
  std::size_t failed = 0;
  std::string last_counts;
  const auto start = std::chrono::steady_clock::now();
  auto last_print = start;
  for (;;) {
    const auto live = liveEntries(ids);
    for (const auto& task : submission.cell_tasks)
      for (std::size_t c : task)
        if (!finished.count(c) && finishedSince(folder, plan, c, submission.written)) {
          finished.insert(c);
          const auto record = finishedCell(folder.cell(plan.cell_ids[c]));
          if (record && !record->ok) {
            ++failed;
            if (!Progress::quiet())
              std::fprintf(stderr, "sweep: cell %s failed: %s\n", record->id.c_str(), record->error.c_str());
          }
        }
    const std::size_t running = static_cast<std::size_t>(std::count_if(live.begin(), live.end(), [&](const auto& e) {
      return e.first.rfind(cells_prefix, 0) == 0 && e.second == "RUNNING";
    }));
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - start).count();
    const std::size_t done = finished.size();
    char counts[160];
    std::snprintf(counts, sizeof counts, "sweep: %zu/%zu cells done, %zu failed, %zu tasks running", done, total,
                  failed, running);
    if (!Progress::quiet() && (counts != last_counts || now - last_print > std::chrono::seconds(60))) {
      if (done > 0 && done < total)
        std::fprintf(stderr, "%s, ETA %.0f s\n", counts,
                     elapsed / static_cast<double>(done) * static_cast<double>(total - done));
      else
        std::fprintf(stderr, "%s\n", counts);
      last_counts = counts;
      last_print = now;
    }
    if (live.empty()) return;
    if (interruptRequested()) {
      std::fprintf(stderr,
                   "sweep: stopped waiting; the Slurm jobs %s go on (scancel them to stop), and write %s when they "
                   "end\n",
                   joined(ids, ", ").c_str(), (folder.dir() / "summary").c_str());
      throwIfInterrupted();
    }
    // squeue asks the controller: poll gently, more so as the sweep goes on (in slices,
    // so that Ctrl-C is answered at once).
    const auto next_poll = now + std::chrono::milliseconds(std::min(10000, 500 + static_cast<int>(elapsed * 10)));
    while (std::chrono::steady_clock::now() < next_poll && !interruptRequested())
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

// What the pending cells need first, as the drives array's entries: the simulated
// drives and the maps not made yet, each once.
std::vector<json> prerequisitesOf(const CellCommands& commands, const SweepFolder& folder, const ExpandedPlan& plan,
                                  const std::vector<std::size_t>& pending) {
  std::vector<json> prerequisites;
  const auto add = [&](const json& entry) {
    if (std::find(prerequisites.begin(), prerequisites.end(), entry) == prerequisites.end())
      prerequisites.push_back(entry);
  };
  for (std::size_t c : pending) {
    const std::size_t r = plan.cells[c].recording;
    if (driveMissing(folder, plan, r)) add({{"recording", r}, {"id", plan.recording_ids[r]}});
    const auto map = commands.mapOf(c);
    if (map && commands.mapMissing(*map)) add({{"map", map->id}, {"identity", map->identity}});
  }
  return prerequisites;
}

}  // namespace

void refuseWhileJobsLive(const SweepFolder& folder) {
  const json jobs = readJobs(folder);
  if (jobs.empty()) return;
  const std::vector<std::string> ids = jobIds(jobs);
  if (!liveEntries(ids).empty())
    throw Error(folder.dir().string() + ": the Slurm jobs " + joined(ids, ", ") +
                " of an earlier sweep are still queued or running in it (wait for them, scancel them, or give "
                "another --out)");
}

void runOnSlurm(SweepFolder& folder, const ExpandedPlan& plan, const std::vector<std::size_t>& pending,
                const CLI::App& simulate, const SlurmOptions& options) {
  if (pending.empty()) {
    collect(folder, plan);
    return;
  }
  warnIfFolderIsLocal(folder.dir());
  fs::create_directories(folder.slurm());
  const std::vector<json> prerequisites = prerequisitesOf(CellCommands(folder, plan, simulate), folder, plan, pending);
  std::vector<std::size_t> prerequisite_indices(prerequisites.size());
  for (std::size_t i = 0; i < prerequisites.size(); ++i) prerequisite_indices[i] = i;
  const std::size_t max_tasks = maxArraySize();
  const auto drive_tasks = chunks(prerequisite_indices, max_tasks);
  const auto cell_tasks = chunks(pending, max_tasks);
  json submission = {{"drives", json::array()}, {"cells", json::array()}};
  for (const auto& task : drive_tasks) {
    json entries = json::array();
    for (std::size_t i : task) entries.push_back(prerequisites[i]);
    submission["drives"].push_back(entries);
  }
  for (const auto& task : cell_tasks) {
    json entries = json::array();
    for (std::size_t c : task) entries.push_back({{"cell", c}, {"id", plan.cell_ids[c]}});
    submission["cells"].push_back(entries);
  }
  writeFileAtomically(folder.slurm() / kSubmission, dumpJson(submission));

  json jobs = json::object();
  writeJobs(folder, jobs);
  try {
    if (!drive_tasks.empty()) {
      jobs["drives"] = submit(folder, "drives", drive_tasks.size(), "", options);
      writeJobs(folder, jobs);
    }
    jobs["cells"] = submit(folder, "cells", cell_tasks.size(), jobs.value("drives", ""), options);
    writeJobs(folder, jobs);
    jobs["collect"] = submit(folder, "collect", 0, jobs["cells"].get<std::string>(), options);
    writeJobs(folder, jobs);
  } catch (const Error&) {
    if (!jobs.empty()) {
      std::vector<std::string> args = {"scancel"};
      for (const std::string& id : jobIds(jobs)) args.push_back(id);
      runProgram(args);
    }
    throw;
  }
  if (!Progress::quiet()) {
    std::fprintf(stderr, "sweep: submitted %zu cells in %zu tasks (Slurm job %s)", pending.size(), cell_tasks.size(),
                 jobs["cells"].get<std::string>().c_str());
    if (jobs.contains("drives"))
      std::fprintf(stderr, " after %zu simulated drives and maps (job %s)", prerequisites.size(),
                   jobs["drives"].get<std::string>().c_str());
    std::fprintf(stderr, ", then the summary (job %s)\n", jobs["collect"].get<std::string>().c_str());
  }
  if (!options.wait) {
    std::printf("submitted; squeue --jobs=%s shows the jobs, and %s is written when they end\n",
                joined(jobIds(jobs), ",").c_str(), (folder.dir() / "summary").c_str());
    return;
  }
  // The aggregation job takes the folder when the cells are done.
  folder.unlock();
  waitForJobs(folder, plan, readSubmission(folder, plan), jobs);
  folder.lock(SweepFolder::Lock::kWaitIfHeld);
  finish(folder, plan);
}

void runSlurmTask(const std::string& kind, const fs::path& dir, const CLI::App& simulate) {
  const ExpandedPlan plan = savedPlan(dir, simulate);
  const OutputPolicy policy{"sweep", {}, false};
  if (kind == "collect") {
    const SweepFolder folder(dir, policy, SweepFolder::Lock::kWaitIfHeld);
    finish(folder, plan);
    return;
  }
  const SweepFolder folder(dir, policy, SweepFolder::Lock::kNone);
  const CellCommands commands(folder, plan, simulate);
  const char* index_text = std::getenv("SLURM_ARRAY_TASK_ID");
  if (!index_text) throw Error("sweep --slurm-task " + kind + " runs as a task of a Slurm job array only");
  const std::size_t index = std::stoul(index_text);
  if (kind == "cells") {
    const Submission submission = readSubmission(folder, plan);
    if (index >= submission.cell_tasks.size())
      throw Error("the sweep's submission has no cells task " + std::to_string(index));
    for (std::size_t c : submission.cell_tasks[index]) {
      const auto record = commands.runCell(c);
      throwIfInterrupted();
      std::fprintf(stderr, "sweep: cell %s %s%s\n", plan.cell_ids[c].c_str(),
                   record->ok ? "ok" : "failed: ", record->error.c_str());
    }
    return;
  }
  if (kind != "drives") throw Error("sweep --slurm-task: unknown task '" + kind + "' (drives, cells or collect)");
  const json tasks = readSubmission(folder, plan).document.at("drives");
  if (index >= tasks.size()) throw Error("the sweep's submission has no drives task " + std::to_string(index));
  std::size_t failed = 0;
  for (const json& entry : tasks[index]) {
    try {
      if (entry.contains("map")) {
        const MapSpec map{entry.at("map").get<std::string>(), entry.at("identity")};
        if (commands.mapMissing(map)) commands.buildMap(map);
      } else {
        const std::size_t r = entry.at("recording").get<std::size_t>();
        if (r >= plan.recording_ids.size() || plan.recording_ids[r] != entry.at("id").get<std::string>())
          throw Error("the plan's recordings changed since it was submitted: run the sweep again");
        if (driveMissing(folder, plan, r)) commands.simulateDrive(r);
      }
    } catch (const InputError& e) {
      // The cells that need it say so; the rest of the task is still made.
      std::fprintf(stderr, "sweep: %s\n", e.what());
      ++failed;
    }
    throwIfInterrupted();
  }
  if (failed) throw Error(std::to_string(failed) + " of the task's simulated drives and maps failed");
}

}  // namespace lidarloc::app::slurm_engine
