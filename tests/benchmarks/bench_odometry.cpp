// The `lidarloc` odometry on the shared real data:
// - BM_OdometryKittiRaw/<threads>: ms per frame (estimate + commit, scans in memory) over
//   the 22 KITTI raw HDL-64 sweeps; counters median_ms and mean_ms.
// - BM_OdometryMulranAccuracy: the MulRan KAIST03 keyframes against their reference
//   poses; counters trans_err_cm and rot_err_deg are the mean errors of the relative
//   motions between consecutive keyframes.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <numeric>
#include <optional>
#include <vector>

#include "pipeline/recording/recording.h"
#include "pipeline/registration/odometry/lidarloc_odometry.h"

namespace {

using namespace lidarloc;

struct LoadedSequence {
  std::vector<PointCloud> scans;
  std::vector<double> timestamps;
  std::vector<Pose> reference;  // empty without ground truth
};

std::optional<LoadedSequence> loadShared(const char* name) {
  const std::filesystem::path root = std::filesystem::path(LIDARLOC_SHARED_DATA_DIR) / name;
  if (!std::filesystem::exists(root)) return std::nullopt;
  const Recording recording = Recording::open(root);
  LoadedSequence seq;
  for (std::size_t i = 0; i < recording.size(); ++i) {
    Frame frame = recording.load(i);
    seq.scans.push_back(std::move(frame.cloud));
    seq.timestamps.push_back(frame.info.timestamp);
    if (frame.info.ground_truth) seq.reference.push_back(*frame.info.ground_truth);
  }
  return seq;
}

const std::optional<LoadedSequence>& kittiRaw() {
  static const std::optional<LoadedSequence> seq = loadShared("kitti-raw-drive");
  return seq;
}

const std::optional<LoadedSequence>& mulran() {
  static const std::optional<LoadedSequence> seq = loadShared("mulran-kaist03");
  return seq;
}

// Runs the odometry over the sequence; returns the motions and the per-frame times.
std::vector<Pose> runOdometry(const LoadedSequence& seq, const nlohmann::json& params, std::vector<double>& frame_ms) {
  const std::unique_ptr<Registration> odometry = createLidarlocOdometry(params);
  std::vector<Pose> motions;
  for (std::size_t i = 0; i < seq.scans.size(); ++i) {
    const auto start = std::chrono::steady_clock::now();
    const FrameRegistration r = odometry->estimate(seq.scans[i], seq.timestamps[i]);
    odometry->commit(r.motion);
    frame_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    motions.push_back(r.motion);
  }
  return motions;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

void reportTimes(benchmark::State& state, const std::vector<double>& frame_ms) {
  state.counters["median_ms"] = median(frame_ms);
  state.counters["mean_ms"] = std::accumulate(frame_ms.begin(), frame_ms.end(), 0.0) / frame_ms.size();
}

void BM_OdometryKittiRaw(benchmark::State& state) {
  const auto& seq = kittiRaw();
  if (!seq) {
    state.SkipWithError("shared data kitti-raw-drive not present");
    return;
  }
  std::vector<double> frame_ms;
  for (auto _ : state) benchmark::DoNotOptimize(runOdometry(*seq, {{"threads", state.range(0)}}, frame_ms));
  state.SetItemsProcessed(static_cast<std::int64_t>(frame_ms.size()));
  reportTimes(state, frame_ms);
}
BENCHMARK(BM_OdometryKittiRaw)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_OdometryMulranAccuracy(benchmark::State& state) {
  const auto& seq = mulran();
  if (!seq || seq->reference.size() != seq->scans.size()) {
    state.SkipWithError("shared data mulran-kaist03 (with poses) not present");
    return;
  }
  std::vector<double> frame_ms;
  std::vector<Pose> motions;
  for (auto _ : state) motions = runOdometry(*seq, {}, frame_ms);
  double translation = 0, rotation = 0;
  for (std::size_t i = 1; i < motions.size(); ++i) {
    const Pose reference = seq->reference[i - 1].inverse() * seq->reference[i];
    const Pose error = reference.inverse() * motions[i];
    translation += error.translation().norm();
    rotation += rotationAngle(error.linear());
  }
  const double pairs = static_cast<double>(motions.size() - 1);
  state.counters["trans_err_cm"] = 100.0 * translation / pairs;
  state.counters["rot_err_deg"] = rotation / pairs * 180.0 / M_PI;
  reportTimes(state, frame_ms);
}
BENCHMARK(BM_OdometryMulranAccuracy)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
