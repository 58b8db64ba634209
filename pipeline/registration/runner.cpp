#include "pipeline/registration/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <optional>

#include "lidarloc/version.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/scan_read_ahead.h"
#include "pipeline/recording/thesis_pairs.h"
#include "pipeline/results/frames_csv.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registry.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr double kPeriodWithoutTimestamps = 0.1;  // s, the 10 Hz the recordings assume

double median(std::vector<double> values) {
  if (values.empty()) return 0;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  if (values.size() % 2) return values[mid];
  const double upper = values[mid];
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + mid));
}

// The thesis' result files are in the recording's native scan frame: for CARLA's
// left-handed frame that is S T S with S = diag(1, -1, 1).
Eigen::Matrix4d inNativeFrame(const Recording& recording, const Pose& transform) {
  if (!recording.nativeFrameLeftHanded()) return transform.matrix();
  const Eigen::Matrix4d s = Eigen::Vector4d(1, -1, 1, 1).asDiagonal();
  return s * transform.matrix() * s;
}

std::string framesCsv(const MethodRun& run) {
  std::vector<results::FrameRow> rows;
  for (const FrameRecord& f : run.frames) {
    const FrameRegistration& r = f.registration;
    rows.push_back({f.index, f.id, f.timestamp, r.fitness, r.inlier_ratio, r.iterations, r.converged, r.points_in,
                    r.points_used, r.time_ms, r.start, f.flagged, f.reason});
  }
  return results::formatFramesCsv(rows);
}

json runJson(const Recording& recording, const MethodRun& run, const PlausibilityLimits& limits) {
  const RunTotals t = run.totals();
  return {{"method", run.method},
          {"parameters", run.parameters},
          {"plausibility", limits.toJson()},
          {"recording",
           {{"path", fs::absolute(recording.root()).lexically_normal().string()},
            {"layout", layoutName(recording.layout())},
            {"frames", recording.size()},
            {"every", run.every}}},
          {"lidarloc_version", kVersion},
          {"totals",
           {{"frames", t.frames},
            {"pairs", t.pairs},
            {"median_ms", t.median_ms},
            {"mean_ms", t.mean_ms},
            {"hz", t.hz},
            {"failures", t.failures}}}};
}

void writeRun(const fs::path& dir, const Recording& recording, const MethodRun& run, const PlausibilityLimits& limits) {
  writeKittiPoses(dir / "poses_kitti.txt", run.poses);
  std::vector<StampedPose> stamped;
  for (std::size_t i = 0; i < run.poses.size(); ++i) stamped.push_back({run.frames[i].timestamp, run.poses[i]});
  writeTumPoses(dir / "poses_tum.txt", stamped);
  const fs::path pairs = dir / "pairs";
  fs::create_directories(pairs);
  for (std::size_t i = 1; i < run.frames.size(); ++i) {
    ThesisPairResult pair;
    pair.source_id = run.frames[i - 1].id;
    pair.target_id = run.frames[i].id;
    pair.fitness = run.frames[i].registration.fitness;
    // The thesis' transform maps the earlier scan's points into the later scan's frame.
    pair.transform = inNativeFrame(recording, run.frames[i].motion.inverse());
    writeThesisPair(pairs, pair);
  }
  writeFileAtomically(dir / "frames.csv", framesCsv(run));
  writeFileAtomically(dir / "run.json", dumpJson(runJson(recording, run, limits)));
}

// The per-method state of one pass.
struct ActiveTask {
  RegistrationTask* task;
  std::size_t frames;  // how many frames this task registers
  MethodRun run;
  Pose last_motion = Pose::Identity();
};

}  // namespace

PlausibilityLimits PlausibilityLimits::fromParameters(const json& params) {
  const ParameterReader p("plausibility", params);
  PlausibilityLimits limits;
  limits.max_speed_mps = p.positive("max_speed_mps");
  limits.max_angular_speed_dps = p.positive("max_angular_speed_dps");
  limits.min_inlier_ratio = p.ratio("min_inlier_ratio");
  limits.reject_unconverged = p.flag("reject_unconverged");
  return limits;
}

json PlausibilityLimits::toJson() const {
  return {{"max_speed_mps", max_speed_mps},
          {"max_angular_speed_dps", max_angular_speed_dps},
          {"min_inlier_ratio", min_inlier_ratio},
          {"reject_unconverged", reject_unconverged}};
}

std::string implausibility(const FrameRegistration& r, double dt, const PlausibilityLimits& limits) {
  if (!r.motion.matrix().allFinite() || !std::isfinite(r.fitness) || !std::isfinite(r.inlier_ratio)) return "diverged";
  if (limits.reject_unconverged && !r.converged) return "unconverged";
  if (r.inlier_ratio < limits.min_inlier_ratio) return "fitness";
  const double period = dt > 0 ? dt : kPeriodWithoutTimestamps;
  if (r.motion.translation().norm() > limits.max_speed_mps * period ||
      rotationAngle(r.motion.linear()) > limits.max_angular_speed_dps * kRadiansPerDegree * period)
    return "motion";
  return {};
}

RunTotals MethodRun::totals() const {
  RunTotals t;
  t.frames = frames.size();
  std::vector<double> times;
  for (std::size_t i = 1; i < frames.size(); ++i) times.push_back(frames[i].registration.time_ms);
  for (const FrameRecord& f : frames) t.failures += f.flagged ? 1 : 0;
  t.pairs = times.size();
  if (times.empty()) return t;
  t.mean_ms = std::accumulate(times.begin(), times.end(), 0.0) / static_cast<double>(times.size());
  t.median_ms = median(times);
  t.hz = t.mean_ms > 0 ? 1000.0 / t.mean_ms : 0.0;
  return t;
}

std::vector<std::string> parseMethodList(const std::string& list) {
  const std::vector<std::string> known = registrationMethods();
  if (list == "all") return known;
  std::vector<std::string> names;
  std::size_t begin = 0;
  while (begin <= list.size()) {
    const std::size_t comma = std::min(list.find(',', begin), list.size());
    const std::string name = list.substr(begin, comma - begin);
    begin = comma + 1;
    if (name.empty()) throw Error("--method " + list + ": empty method name");
    if (std::find(names.begin(), names.end(), name) != names.end())
      throw Error("--method " + list + ": " + name + " is named twice");
    names.push_back(name);
  }
  for (const std::string& name : names)
    if (std::find(known.begin(), known.end(), name) == known.end()) createRegistration(name);  // throws, listing them
  return names;
}

RegistrationSetup setUpRegistration(const std::vector<std::string>& methods, const ParameterOverrides& overrides) {
  static const char* kPlausibility = "plausibility";
  const std::vector<std::string> known = registrationMethods();
  const ParameterDefaults& defaults = ParameterDefaults::builtin();
  // Errors about a parameter say where it was set.
  auto withOrigin = [&](const std::string& section, auto&& create) {
    try {
      return create();
    } catch (const NotInThisExecutable&) {
      throw;  // not about a parameter
    } catch (const Error& e) {
      const std::string origin = overrides.origin(section);
      if (origin.empty()) throw;
      throw Error(origin + ": " + e.what());
    }
  };
  // Every override is checked, also those of methods not selected this time (and the
  // localizer's, so that one file can configure run and localize).
  for (const std::string& section : overrides.sections()) {
    if (section != kPlausibility && section != kLocalizeSection &&
        std::find(known.begin(), known.end(), section) == known.end())
      throw Error(overrides.origin(section) + ": unknown section '" + section +
                  "' (expected a method name, 'plausibility' or 'localize')");
    if (defaults.has(section))
      withOrigin(section, [&] { return defaults.merged(section, overrides.section(section)); });
  }
  RegistrationSetup setup;
  setup.limits = withOrigin(kPlausibility, [&] {
    return PlausibilityLimits::fromParameters(defaults.merged(kPlausibility, overrides.section(kPlausibility)));
  });
  for (const std::string& name : methods)
    setup.tasks.push_back({withOrigin(name, [&] { return createRegistration(name, overrides.section(name)); }), 0});
  return setup;
}

std::vector<MethodRun> registerRecording(const Recording& recording, std::vector<RegistrationTask>& tasks,
                                         const PassOptions& options) {
  if (recording.size() == 0 || recording.info(0).scan_path.empty())
    throw InputError(recording.root(), "has no scans to register (poses only)");
  if (options.every < 1) throw Error("every must be at least 1 (register every N-th frame)");
  std::vector<std::size_t> selected;
  for (std::size_t i = 0; i < recording.size(); i += options.every) selected.push_back(i);
  if (options.max_frames && selected.size() > options.max_frames) selected.resize(options.max_frames);
  const std::size_t pass_frames = selected.size();
  const Pose start = recording.info(0).ground_truth.value_or(Pose::Identity());

  std::vector<ActiveTask> active;
  std::size_t frames_to_read = 0;
  for (RegistrationTask& task : tasks) {
    ActiveTask a{&task, task.max_frames ? std::min(task.max_frames, pass_frames) : pass_frames, {}, Pose::Identity()};
    a.run.method = task.method->name();
    a.run.parameters = task.method->parameters();
    a.run.every = options.every;
    frames_to_read = std::max(frames_to_read, a.frames);
    active.push_back(std::move(a));
  }

  using Clock = std::chrono::steady_clock;
  Progress progress("registering", frames_to_read);
  std::optional<ScanReadAhead> read_ahead;
  selected.resize(frames_to_read);
  if (options.read_ahead) read_ahead.emplace(recording, selected);
  for (std::size_t i = 0; i < frames_to_read; ++i) {
    throwIfInterrupted();
    const Frame frame = read_ahead ? read_ahead->next() : recording.load(selected[i]);
    const double dt = i > 0 ? frame.info.timestamp - recording.info(selected[i - 1]).timestamp : 0.0;
    for (ActiveTask& a : active) {
      if (i >= a.frames) continue;
      throwIfInterrupted();
      FrameRecord record;
      record.index = i;
      record.id = frame.info.id;
      record.timestamp = frame.info.timestamp;
      const auto begin = Clock::now();
      try {
        record.registration = a.task->method->estimate(frame.cloud, frame.info.timestamp);
      } catch (const InputError&) {
        throw;
      } catch (const Interrupted&) {
        throw;
      } catch (const Error& e) {
        // What a method cannot do with a scan (a VoxelGrid that would overflow) names it.
        throw InputError(frame.info.scan_path, e.what());
      }
      record.motion = record.registration.motion;
      if (i > 0) {
        record.reason = implausibility(record.registration, dt, options.limits);
        record.flagged = !record.reason.empty();
        if (record.flagged) record.motion = a.last_motion;  // constant-velocity prediction
      } else {
        record.motion = Pose::Identity();
      }
      a.task->method->commit(record.motion);
      record.registration.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - begin).count();
      a.run.poses.push_back(i == 0 ? start : Pose(a.run.poses.back() * record.motion));
      a.last_motion = record.motion;
      a.run.frames.push_back(std::move(record));
    }
    progress.advance();
  }
  progress.finish();

  std::vector<MethodRun> runs;
  for (ActiveTask& a : active) {
    a.run.parameters = a.task->method->parameters();  // with what the method derived from the data
    runs.push_back(std::move(a.run));
  }
  return runs;
}

ResultFolders::ResultFolders(const fs::path& results, const std::vector<std::string>& methods,
                             const OutputPolicy& policy)
    : methods_(methods), results_(results, policy) {
  for (const std::string& m : methods_) folders_.push_back(std::make_unique<AtomicDirectory>(results / m, policy));
}

void ResultFolders::writeAndCommit(const Recording& recording, const std::vector<MethodRun>& runs,
                                   const PlausibilityLimits& limits) {
  if (runs.size() != methods_.size())
    throw Error("expected results of " + std::to_string(methods_.size()) + " methods, got " +
                std::to_string(runs.size()));
  for (const MethodRun& run : runs) {
    const auto it = std::find(methods_.begin(), methods_.end(), run.method);
    if (it == methods_.end()) throw Error("no result folder was prepared for method " + run.method);
    const fs::path folder = folders_[static_cast<std::size_t>(it - methods_.begin())]->path();
    writeRun(folder, recording, run, limits);
    for (const auto& [name, contents] : run.extra_files) writeFileAtomically(folder / name, contents);
  }
  // Nothing is renamed into place unless every folder was written completely.
  throwIfInterrupted();
  std::vector<AtomicDirectory*> outputs;
  for (auto& folder : folders_) outputs.push_back(folder.get());
  AtomicDirectory::commitAll(outputs);
  results_.keep();
}

}  // namespace lidarloc
