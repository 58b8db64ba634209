// lidarloc bench: every method side by side on the same scans, in one process: time
// per frame on real KITTI HDL-64 sweeps, and the accuracy of the relative motions on
// recordings with ground truth (MulRan KAIST03 and any --gt-recording), and whole
// passes over any --end-to-end recording, reading included. Prints Markdown tables on
// stdout.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "lidarloc/version.h"
#include "pipeline/common/error.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registry.h"
#include "pipeline/registration/runner.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct BenchOptions {
  std::string kitti;
  std::string mulran;
  std::vector<std::string> gt_recordings;
  std::vector<std::string> end_to_end;
  std::string methods = "all";
  std::size_t max_pairs = 0;
  std::vector<std::string> limits;
  std::vector<std::string> configs;
  std::vector<std::string> assignments;
};

// The shared data folder: $LIDARLOC_DATA_DIR, else the one beside the source tree.
fs::path sharedDataDir() {
  if (const char* env = std::getenv("LIDARLOC_DATA_DIR"); env && *env) return env;
  return LIDARLOC_DEFAULT_DATA_DIR;
}

std::map<std::string, std::size_t> parseLimits(const std::vector<std::string>& limits) {
  std::map<std::string, std::size_t> pairs;
  for (const std::string& limit : limits) {
    const std::size_t eq = limit.find('=');
    char* end = nullptr;
    const long long n = eq == std::string::npos ? -1 : std::strtoll(limit.c_str() + eq + 1, &end, 10);
    if (n < 0 || end != limit.c_str() + limit.size())
      throw Error("--limit " + limit + ": expected METHOD=PAIRS (e.g. thesis-icp=3; 0 = no limit)");
    pairs[limit.substr(0, eq)] = static_cast<std::size_t>(n);
  }
  return pairs;
}

struct MethodSelection {
  std::vector<std::string> methods;
  std::map<std::string, std::size_t> max_pairs;  // 0 = all
  ParameterOverrides overrides;
};

// One pass of the methods over a recording, each limited to its number of pairs.
std::vector<MethodRun> benchPass(const Recording& recording, const MethodSelection& selection,
                                 const std::vector<std::string>& methods, bool read_ahead = true) {
  RegistrationSetup setup = setUpRegistration(methods, selection.overrides);
  for (RegistrationTask& task : setup.tasks) {
    const std::size_t pairs = selection.max_pairs.at(task.method->name());
    task.max_frames = pairs ? pairs + 1 : 0;
  }
  PassOptions options{setup.limits, 0};
  options.read_ahead = read_ahead;
  return registerRecording(recording, setup.tasks, options);
}

std::vector<MethodRun> benchPass(const Recording& recording, const MethodSelection& selection) {
  return benchPass(recording, selection, selection.methods);
}

std::size_t medianPointsUsed(const MethodRun& run) {
  std::vector<std::size_t> points;
  for (std::size_t i = 1; i < run.frames.size(); ++i) points.push_back(run.frames[i].registration.points_used);
  if (points.empty()) return 0;
  std::nth_element(points.begin(), points.begin() + points.size() / 2, points.end());
  return points[points.size() / 2];
}

void speedTable(const fs::path& path, const MethodSelection& selection) {
  const Recording recording = Recording::open(path);
  // Each method in a pass of its own: in one pass the methods take turns on every scan, and
  // each would start on caches the others had filled. Scans are read between registrations,
  // so that reading takes no core from the method being timed.
  std::vector<MethodRun> runs;
  for (const std::string& method : selection.methods)
    runs.push_back(std::move(benchPass(recording, selection, {method}, false).front()));
  double fastest_ms = 0;
  for (const MethodRun& run : runs) {
    const RunTotals t = run.totals();
    if (t.pairs > 0 && (fastest_ms == 0 || t.median_ms < fastest_ms)) fastest_ms = t.median_ms;
  }
  const std::size_t scan_points = recording.load(0).cloud.size();
  std::printf(
      "\n### Speed: %s\n\n%zu scans, %zu points in the first; each method in a pass of its own, scans read "
      "between registrations; time per frame is estimate() + commit() (scan reading excluded); x fastest: median over "
      "the fastest method's "
      "median.\n\n",
      path.string().c_str(), recording.size(), scan_points);
  std::printf("| method | pairs | median ms | mean ms | Hz | x fastest | points used | flagged |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const MethodRun& run : runs) {
    const RunTotals t = run.totals();
    std::printf("| %s | %zu | %.1f | %.1f | %.2f | %.1f | %zu | %zu |\n", run.method.c_str(), t.pairs, t.median_ms,
                t.mean_ms, t.hz, fastest_ms > 0 ? t.median_ms / fastest_ms : 0.0, medianPointsUsed(run), t.failures);
  }
  std::fflush(stdout);
}

void accuracyTable(const fs::path& path, const MethodSelection& selection) {
  const Recording recording = Recording::open(path);
  if (!recording.hasGroundTruth()) throw InputError(path, "has no ground-truth poses: no accuracy to measure");
  const std::vector<MethodRun> runs = benchPass(recording, selection);
  std::printf(
      "\n### Accuracy: %s\n\n%zu frames; relative-motion error between consecutive frames against the "
      "ground truth, mean over the pairs registered.\n\n",
      path.string().c_str(), recording.size());
  std::printf("| method | pairs | translation error cm | rotation error deg | flagged | median ms |\n");
  std::printf("|---|---:|---:|---:|---:|---:|\n");
  for (const MethodRun& run : runs) {
    double translation = 0, rotation = 0;
    for (std::size_t k = 1; k < run.frames.size(); ++k) {
      const Pose reference = recording.info(k - 1).ground_truth->inverse() * *recording.info(k).ground_truth;
      const Pose error = reference.inverse() * run.frames[k].motion;
      translation += error.translation().norm();
      rotation += rotationAngle(error.linear());
    }
    const RunTotals t = run.totals();
    const double pairs = std::max<double>(1.0, static_cast<double>(t.pairs));
    std::printf("| %s | %zu | %.2f | %.3f | %zu | %.1f |\n", run.method.c_str(), t.pairs, 100.0 * translation / pairs,
                rotation / pairs / kRadiansPerDegree, t.failures, t.median_ms);
  }
  std::fflush(stdout);
}

// Bytes of scan data per frame: the scan files', or the bag's, over the frames.
double megabytesPerFrame(const Recording& recording) {
  std::vector<fs::path> files;
  for (std::size_t i = 0; i < recording.size(); ++i) files.push_back(recording.info(i).scan_path);
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  double bytes = 0;
  for (const fs::path& file : files) bytes += static_cast<double>(fs::file_size(file));
  return bytes / 1e6 / static_cast<double>(std::max<std::size_t>(1, recording.size()));
}

// Each method's pass timed whole, twice: scans read between registrations, then read
// ahead on their own thread. The first gives reading and registration each alone (no
// contention for the cores), the second what a user waits for.
void endToEndTable(const fs::path& path, const MethodSelection& selection) {
  const Recording recording = Recording::open(path);
  std::printf(
      "\n### End to end: %s\n\n%zu frames, %.2f MB of scan data per frame. A pass is timed whole: reading, "
      "registration and bookkeeping; \"alone\" rates come from the pass that reads each scan between "
      "registrations.\n\n",
      path.string().c_str(), recording.size(), megabytesPerFrame(recording));
  std::printf(
      "| method | frames | reading alone, frames/s | registration alone, Hz | reading between, frames/s | "
      "read ahead, frames/s | read ahead / registration |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point begin) { return std::chrono::duration<double>(Clock::now() - begin).count(); };
  for (const std::string& method : selection.methods) {
    auto begin = Clock::now();
    const MethodRun between = benchPass(recording, selection, {method}, false).front();
    const double between_s = seconds(begin);
    begin = Clock::now();
    const MethodRun ahead = benchPass(recording, selection, {method}, true).front();
    const double ahead_s = seconds(begin);
    double registration_s = 0;
    for (const FrameRecord& frame : between.frames) registration_s += frame.registration.time_ms / 1000.0;
    const auto frames = static_cast<double>(between.frames.size());
    const double registration_hz = frames / registration_s;
    std::printf("| %s | %zu | %.1f | %.1f | %.1f | %.1f | %.2f |\n", method.c_str(), between.frames.size(),
                frames / std::max(1e-9, between_s - registration_s), registration_hz, frames / between_s,
                static_cast<double>(ahead.frames.size()) / ahead_s,
                static_cast<double>(ahead.frames.size()) / ahead_s / registration_hz);
    std::fflush(stdout);
  }
}

void bench(const BenchOptions& o, bool kitti_given, bool mulran_given) {
  MethodSelection selection;
  for (const std::string& file : o.configs) selection.overrides.addFile(file);
  for (const std::string& assignment : o.assignments) selection.overrides.addAssignment(assignment);
  selection.methods = parseMethodList(o.methods);
  const std::map<std::string, std::size_t> limits = parseLimits(o.limits);
  const std::vector<std::string> known = registrationMethods();
  for (const auto& [method, pairs] : limits)
    if (std::find(known.begin(), known.end(), method) == known.end())
      throw Error("--limit " + method + "=" + std::to_string(pairs) + ": unknown method");
  for (const std::string& method : selection.methods) {
    std::size_t pairs = o.max_pairs;
    if (const auto it = limits.find(method); it != limits.end() && it->second)
      pairs = pairs ? std::min(pairs, it->second) : it->second;
    selection.max_pairs[method] = pairs;
  }

  // Every method is created once before anything is printed: a bad parameter fails
  // here, and the lean executable hands a PCL method to lidarloc-full before output.
  setUpRegistration(selection.methods, selection.overrides);

  std::printf("## lidarloc %s bench\n\n%u hardware threads. Limits: ", kVersion, std::thread::hardware_concurrency());
  for (const std::string& method : selection.methods)
    if (selection.max_pairs[method]) std::printf("%s first %zu pairs; ", method.c_str(), selection.max_pairs[method]);
  std::printf("other methods all pairs.\n");

  // A data set named on the command line must exist; the shared default is skipped
  // with a note where it is absent.
  const fs::path kitti = kitti_given ? fs::path(o.kitti) : sharedDataDir() / "kitti-raw-drive";
  if (kitti_given || fs::exists(kitti))
    speedTable(kitti, selection);
  else
    std::fprintf(stderr, "bench: %s not found, speed table skipped (--kitti DIR)\n", kitti.string().c_str());
  const fs::path mulran = mulran_given ? fs::path(o.mulran) : sharedDataDir() / "mulran-kaist03";
  if (mulran_given || fs::exists(mulran))
    accuracyTable(mulran, selection);
  else
    std::fprintf(stderr, "bench: %s not found, accuracy table skipped (--mulran DIR)\n", mulran.string().c_str());
  for (const std::string& path : o.gt_recordings) accuracyTable(path, selection);
  for (const std::string& path : o.end_to_end) endToEndTable(path, selection);
}

}  // namespace

void registerBenchCommand(CLI::App& app) {
  static BenchOptions options;
  auto* cmd = app.add_subcommand(
      "bench", "Compare the registration methods side by side: speed on KITTI sweeps, accuracy against ground truth");
  auto* kitti = cmd->add_option("--kitti", options.kitti,
                                "Folder of real sweeps for the speed table (default: shared data kitti-raw-drive)");
  auto* mulran = cmd->add_option("--mulran", options.mulran,
                                 "Recording with ground truth for the accuracy table (default: shared mulran-kaist03)");
  cmd->add_option("--gt-recording", options.gt_recordings, "Further recordings with ground truth (may repeat)");
  cmd->add_option("--end-to-end", options.end_to_end,
                  "Recording to time whole passes over, reading included, with and without read-ahead (may repeat)");
  cmd->add_option("-m,--method", options.methods, "Methods, comma-separated, or 'all'")->capture_default_str();
  cmd->add_option("--max-pairs", options.max_pairs,
                  "Register at most N pairs per recording with every method (0: all)");
  cmd->add_option("--limit", options.limits,
                  "METHOD=PAIRS: fewer pairs for a slow method, e.g. thesis-icp=3 (may repeat; 0 = no limit)");
  cmd->add_option("-c,--config", options.configs, "Parameter file, JSON or YAML (as for run)");
  cmd->add_option("--set", options.assignments, "One parameter, METHOD.NAME=VALUE (as for run)");
  cmd->callback([kitti, mulran] { bench(options, kitti->count() > 0, mulran->count() > 0); });
}

}  // namespace lidarloc::app
