// Maps without ground truth: `lidarloc slam` beside the odometry it closes the loops of,
// the maps made from their poses measured by `map-eval`, and its loops checked against
// the ground truth on drives through downtown's repetitive blocks. Prints tables and
// the targets of issue 30 it meets.
//
//   bench_slam [--work DIR] [--drives N]
//     --work    where recordings and results go (default: a folder under the build;
//               recordings already there are reused)
//     --drives  loop drives for precision and recall (default 10)
//
// Cases, all simulated on the realistic simulator with a vlp16:
// - a 5-minute drive lap after lap around a downtown block (3000 frames, seed 1):
//   `run -m lidarloc` and `slam`, `eval --align se3`; maps at 0.1 m from the ground
//   truth's and from slam's poses, each through `map-eval --town downtown --align`
//   (moved rigidly onto the town first: the slam map has a frame of its own); the same
//   route driven again among other traffic (traffic seed 2), localized in each map
//   (`eval --align se3`: the slam map has its own frame);
// - N drives of 1200 frames around a downtown block (seeds 1..N): every accepted loop
//   of `loops.csv` against the ground truth (right when the measured relative pose lies
//   within 0.3 m and 1 degree of heading of the truth's). Recall: the
//   share of the revisits (a point every 6 m of the path that passes within 3 m of
//   where it was at least 50 m before) with an accepted right loop within 6 m;
// - the shared MulRan KAIST03 keyframes, when present: slam beside the odometry.
// Targets: slam's ATE at most 1/5 of the odometry's and at most 0.5 m; the slam map's
// median accuracy within 1.5x of the ground-truth map's; localizing in the slam map
// within 2x of the ATE in the ground-truth map; no wrong loop accepted; on MulRan, slam
// no worse than the odometry.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/recording/recording.h"

namespace fs = std::filesystem;
using namespace lidarloc;

namespace {

const std::string kCli = LIDARLOC_CLI;
const fs::path kShared = LIDARLOC_SHARED_DATA_DIR;

void runOrDie(const std::string& command) {
  std::fprintf(stderr, "+ %s\n", command.c_str());
  if (std::system((command + " > /dev/null").c_str()) != 0) {
    std::fprintf(stderr, "bench_slam: failed: %s\n", command.c_str());
    std::exit(1);
  }
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

nlohmann::json readJson(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

double ateOf(const fs::path& eval, const std::string& method) {
  const nlohmann::json metrics = readJson(eval / "metrics.json");
  for (const auto& m : metrics.at("methods"))
    if (m.at("folder") == method) return m.at("ate").at("translation_m").at("rmse").get<double>();
  std::fprintf(stderr, "bench_slam: no %s in %s\n", method.c_str(), eval.c_str());
  std::exit(1);
}

fs::path simulated(const fs::path& work, const std::string& name, const std::string& options) {
  const fs::path recording = work / name;
  if (!fs::exists(recording / "recording.json"))
    runOrDie(kCli + " --quiet simulate --format binary --lidar vlp16 " + options + " --out " + quoted(recording));
  return recording;
}

struct LoopCheck {
  std::size_t accepted = 0, right = 0, revisits = 0, found = 0;
};

// Every accepted loop of loops.csv against the recording's ground truth, and the
// revisits it found.
LoopCheck checkLoops(const fs::path& recording_dir, const fs::path& loops_csv) {
  const Recording recording = Recording::open(recording_dir);
  std::vector<Eigen::Vector3d> truth;
  for (const FrameInfo& f : recording.frames()) truth.push_back(f.ground_truth->translation());
  std::vector<double> path = {0};
  for (std::size_t i = 1; i < truth.size(); ++i) path.push_back(path.back() + (truth[i] - truth[i - 1]).norm());
  LoopCheck check;
  std::vector<std::size_t> right_queries;
  std::ifstream in(loops_csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    if (cells.size() < 14 || cells[8] != "1") continue;
    ++check.accepted;
    const std::size_t q = std::stoul(cells[0]), m = std::stoul(cells[1]);
    const Pose measured = makePose(Eigen::Vector3d(std::stod(cells[10]), std::stod(cells[11]), std::stod(cells[12])),
                                   RollPitchYaw{0, 0, std::stod(cells[13]) * M_PI / 180});
    // Right: the measured relative pose is the truth's, however far apart the two are.
    const Pose relative = recording.info(m).ground_truth->inverse() * *recording.info(q).ground_truth;
    const double yaw_error = std::remainder(
        std::atan2(relative.linear()(1, 0), relative.linear()(0, 0)) - std::stod(cells[13]) * M_PI / 180, 2 * M_PI);
    if ((relative.translation() - measured.translation()).norm() <= 0.3 && std::abs(yaw_error) <= M_PI / 180)
      ++check.right, right_queries.push_back(q);
  }
  // Revisits: a point every 6 m of the path within 3 m of where it was 50 m or more before.
  double last = -1e9;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (path[i] - last < 6.0) continue;
    bool revisit = false;
    for (std::size_t j = 0; j < i && path[i] - path[j] >= 50.0; ++j)
      if ((truth[i] - truth[j]).norm() <= 3.0) revisit = true;
    if (!revisit) continue;
    last = path[i];
    ++check.revisits;
    for (std::size_t q : right_queries)
      if (std::abs(path[q] - path[i]) <= 6.0) {
        ++check.found;
        break;
      }
  }
  return check;
}

const char* verdict(bool met) { return met ? "met" : "MISSED"; }

}  // namespace

int main(int argc, char** argv) {
  fs::path work = fs::path(LIDARLOC_BENCH_BINARY_DIR) / "slam";
  int drives = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--work" && i + 1 < argc) {
      work = argv[++i];
    } else if (arg == "--drives" && i + 1 < argc) {
      drives = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: bench_slam [--work DIR] [--drives N]\n");
      return 2;
    }
  }
  fs::create_directories(work);

  // The 5-minute drive: odometry and slam, their maps, localization in them.
  const std::string route = "--town downtown --route loop --loop-blocks 1 1 --seed 1 --frames 3000";
  const fs::path drive = simulated(work, "drive", route), again = simulated(work, "again", route + " --traffic-seed 2");
  const fs::path results = work / "drive-results", eval = work / "drive-eval";
  runOrDie(kCli + " --quiet run " + quoted(drive) + " -m lidarloc --out " + quoted(results) + " --force");
  runOrDie(kCli + " --quiet slam " + quoted(drive) + " --out " + quoted(results) + " --force");
  runOrDie(kCli + " --quiet eval " + quoted(results) + " --gt " + quoted(drive) + " --align se3 --out " + quoted(eval) +
           " --force");
  const double odometry_ate = ateOf(eval, "lidarloc"), slam_ate = ateOf(eval, "slam");
  const nlohmann::json slam_run = readJson(results / "slam" / "run.json");
  const LoopCheck drive_loops = checkLoops(drive, results / "slam" / "loops.csv");

  struct MapCase {
    const char* name;
    std::string poses;
    double median = 0, completeness = 0, localize_ate = 0;
  };
  std::vector<MapCase> maps = {{"ground truth", ""}, {"slam", " --poses " + quoted(results / "slam")}};
  for (MapCase& m : maps) {
    const std::string tag = m.poses.empty() ? "truth" : "slam";
    const fs::path map = work / ("map-" + tag), accuracy = work / ("map-" + tag + "-eval");
    const fs::path localized = work / ("localized-" + tag), localized_eval = work / ("localized-" + tag + "-eval");
    runOrDie(kCli + " --quiet map " + quoted(drive) + m.poses + " --voxel 0.1 --out " + quoted(map) + " --force");
    // Both maps moved onto the town first: the slam map has a frame of its own.
    runOrDie(kCli + " --quiet map-eval " + quoted(map) + " --town downtown --align --recording " + quoted(drive) +
             " --out " + quoted(accuracy) + " --force");
    const nlohmann::json metrics = readJson(accuracy / "metrics.json");
    m.median = metrics.at("accuracy").at("static").at("median_m").get<double>();
    m.completeness = metrics.at("completeness").at("share").get<double>();
    runOrDie(kCli + " --quiet localize " + quoted(again) + " --map " + quoted(map) + " --out " + quoted(localized) +
             " --force");
    runOrDie(kCli + " --quiet eval " + quoted(localized) + " --gt " + quoted(again) + " --align se3 --out " +
             quoted(localized_eval) + " --force");
    m.localize_ate = ateOf(localized_eval, "localize");
  }

  // Loops against the ground truth over drives through downtown.
  LoopCheck all;
  for (int d = 1; d <= drives; ++d) {
    const std::string name = "loop-" + std::to_string(d);
    const fs::path recording = simulated(
        work, name, "--town downtown --route loop --loop-blocks 1 1 --frames 1200 --seed " + std::to_string(d));
    const fs::path out = work / (name + "-results");
    runOrDie(kCli + " --quiet slam " + quoted(recording) + " --out " + quoted(out) + " --force");
    const LoopCheck c = checkLoops(recording, out / "slam" / "loops.csv");
    std::printf("drive %2d: %3zu loops accepted, %3zu right; %3zu revisits, %3zu found\n", d, c.accepted, c.right,
                c.revisits, c.found);
    all.accepted += c.accepted, all.right += c.right, all.revisits += c.revisits, all.found += c.found;
  }

  // Real keyframes.
  std::optional<std::pair<double, double>> mulran;
  const fs::path kaist = kShared / "mulran-kaist03";
  if (fs::exists(kaist)) {
    const fs::path out = work / "mulran-results", out_eval = work / "mulran-eval";
    runOrDie(kCli + " --quiet run " + quoted(kaist) + " -m lidarloc --out " + quoted(out) + " --force");
    runOrDie(kCli + " --quiet slam " + quoted(kaist) + " --out " + quoted(out) + " --force");
    runOrDie(kCli + " --quiet eval " + quoted(out) + " --gt " + quoted(kaist) + " --align se3 --out " +
             quoted(out_eval) + " --force");
    mulran = std::make_pair(ateOf(out_eval, "lidarloc"), ateOf(out_eval, "slam"));
  }

  std::printf("\n5-minute drive around a downtown block (vlp16, 3000 frames):\n");
  std::printf("| | odometry | slam |\n|---|---:|---:|\n");
  std::printf("| ATE RMSE (se3) | %.3f m | %.3f m |\n", odometry_ate, slam_ate);
  std::printf("| loops | | %zu accepted of %zu candidates, %zu right by the truth |\n", drive_loops.accepted,
              slam_run.at("parameters").at("slam").at("loop_candidates").get<std::size_t>(), drive_loops.right);
  std::printf("\n| map (0.1 m) | median accuracy | completeness (10 cm) | localize ATE (se3), second drive |\n");
  std::printf("|---|---:|---:|---:|\n");
  for (const MapCase& m : maps)
    std::printf("| %s poses | %.1f cm | %.1f %% | %.3f m |\n", m.name, 100 * m.median, 100 * m.completeness,
                m.localize_ate);
  std::printf(
      "\nLoops over %d drives of 1200 frames around a downtown block: %zu accepted, %zu right "
      "(precision %.3f); %zu of %zu revisits found (recall %.3f)\n",
      drives, all.accepted, all.right, all.accepted ? double(all.right) / all.accepted : 1.0, all.found, all.revisits,
      all.revisits ? double(all.found) / all.revisits : 0.0);
  if (mulran)
    std::printf("MulRan KAIST03 keyframes: odometry %.3f m, slam %.3f m ATE (se3)\n", mulran->first, mulran->second);

  std::printf("\nTargets:\n");
  std::printf("- slam ATE at most 1/5 of the odometry's (%.3f <= %.3f): %s\n", slam_ate, odometry_ate / 5,
              verdict(slam_ate <= odometry_ate / 5));
  std::printf("- slam ATE at most 0.5 m (%.3f): %s\n", slam_ate, verdict(slam_ate <= 0.5));
  std::printf("- slam map's median accuracy within 1.5x of the ground-truth map's (%.1f vs %.1f cm): %s\n",
              100 * maps[1].median, 100 * maps[0].median, verdict(maps[1].median <= 1.5 * maps[0].median));
  std::printf("- localizing in the slam map within 2x of the ground-truth map (%.3f vs %.3f m): %s\n",
              maps[1].localize_ate, maps[0].localize_ate, verdict(maps[1].localize_ate <= 2 * maps[0].localize_ate));
  std::printf("- no wrong loop accepted (%zu of %zu right): %s\n", all.right + drive_loops.right,
              all.accepted + drive_loops.accepted,
              verdict(all.right == all.accepted && drive_loops.right == drive_loops.accepted));
  if (mulran)
    std::printf("- MulRan: slam no worse than the odometry (%.3f vs %.3f m): %s\n", mulran->second, mulran->first,
                verdict(mulran->second <= mulran->first));
  return 0;
}
