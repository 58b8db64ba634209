// Sparse keyframes and large rotations between scans: the `lidarloc` odometry beside
// PCL GICP (the same prediction, the same runner) on drives where frames are far
// apart. Prints one table and the targets of issue 28 it meets.
//
//   bench_keyframes [--work DIR] [--quick] [--set METHOD.NAME=VALUE]...
//     --work   where recordings and results go (default: a folder under the build)
//     --quick  the 2 Hz and 1 Hz suburb vlp16 drives and one decimated drive only
//     --set    a parameter for `run` (lidarloc.recovery=false shows what recovery adds)
//
// Cases, each simulated on the realistic simulator (seed 3) or read from the shared data:
// - keyframe drives: `simulate --sensor-tick 0.5` (2 Hz, 60 frames) and `--sensor-tick 1`
//   (1 Hz, 40 frames), both towns, hdl64 and vlp16;
// - decimated drives: a 10 Hz drive of 300 frames registered whole, then `run --every 5`
//   and `--every 10`;
// - the Livox-like `livox-avia` preset in suburb, forward-looking and mounted sideways
//   (yaw 90 degrees), at 10 Hz (150 frames) and 2 Hz (60 frames);
// - the shared MulRan KAIST03 and HKU Livox Avia keyframes, when present.
// Each case runs `lidarloc-full run -m lidarloc,pcl-gicp`, then `lidarloc eval --align se3`;
// the table gives the ATE RMSE (se3) of both, lidarloc's flagged frames and the frames
// whose accepted alignment started elsewhere than at the prediction (recovery).
// Targets: lidarloc's ATE no worse than GICP's on every case, and on a decimated drive
// within 2x of its own ATE on the 10 Hz drive it was decimated from. A second table runs
// lidarloc on the real keyframes again at six settings a few percent from the defaults,
// and gives the range of its ATE: whether a met target holds there too.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kCli = LIDARLOC_CLI, kFullCli = LIDARLOC_FULL_CLI;
const fs::path kShared = LIDARLOC_SHARED_DATA_DIR;

void runOrDie(const std::string& command) {
  std::fprintf(stderr, "+ %s\n", command.c_str());
  if (std::system((command + " > /dev/null").c_str()) != 0) {
    std::fprintf(stderr, "bench_keyframes: failed: %s\n", command.c_str());
    std::exit(1);
  }
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

struct MethodResult {
  double ate = 0;
  std::size_t flagged = 0, recovered = 0, frames = 0;
};

MethodResult readMethod(const fs::path& results, const fs::path& eval, const std::string& method) {
  MethodResult r;
  std::ifstream metrics(eval / "metrics.json");
  const nlohmann::json j = nlohmann::json::parse(metrics);
  for (const auto& m : j.at("methods"))
    if (m.at("folder") == method) r.ate = m.at("ate").at("translation_m").at("rmse").get<double>();
  std::ifstream frames(results / method / "frames.csv");
  std::string line;
  std::getline(frames, line);
  while (std::getline(frames, line)) {
    std::vector<std::string> cells;
    std::stringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    if (cells.size() < 12) continue;
    ++r.frames;
    r.flagged += cells[11] == "1";
    r.recovered += !cells[10].empty() && cells[10] != "prediction";
  }
  return r;
}

struct Case {
  std::string name;
  fs::path recording;
  int every = 1;
  std::string decimated_from;  // the case whose ATE this one is compared with
  MethodResult lidarloc, gicp;
};

void registerCase(Case& c, const fs::path& work, const std::string& run_options) {
  const fs::path results = work / (c.name + "-results"), eval = work / (c.name + "-eval");
  std::string run =
      kFullCli + " run " + quoted(c.recording) + " -m lidarloc,pcl-gicp --out " + quoted(results) + run_options;
  if (c.every > 1) run += " --every " + std::to_string(c.every);
  runOrDie(run);
  runOrDie(kCli + " eval " + quoted(results) + " --gt " + quoted(c.recording) + " --align se3 --out " + quoted(eval));
  c.lidarloc = readMethod(results, eval, "lidarloc");
  c.gicp = readMethod(results, eval, "pcl-gicp");
}

// lidarloc alone with extra `run` options: its ATE RMSE (se3).
double lidarlocAte(const fs::path& recording, const fs::path& work, const std::string& name,
                   const std::string& run_options) {
  const fs::path results = work / (name + "-results"), eval = work / (name + "-eval");
  runOrDie(kFullCli + " run " + quoted(recording) + " -m lidarloc --out " + quoted(results) + run_options);
  runOrDie(kCli + " eval " + quoted(results) + " --gt " + quoted(recording) + " --align se3 --out " + quoted(eval));
  return readMethod(results, eval, "lidarloc").ate;
}

// Settings a few percent from the defaults (assets/config/registration.json): a result
// that holds only at the defaults is luck, not a property of the method.
const std::vector<std::string> kNearbySettings = {
    "lidarloc.convergence=0.00009", "lidarloc.convergence=0.00011",        "lidarloc.max_iterations=90",
    "lidarloc.max_iterations=110",  "lidarloc.recovery_inlier_ratio=0.78", "lidarloc.recovery_inlier_ratio=0.82"};

}  // namespace

int main(int argc, char** argv) {
  fs::path work = fs::path(LIDARLOC_BENCH_BINARY_DIR) / "keyframes";
  bool quick = false;
  std::string run_options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--work" && i + 1 < argc) {
      work = argv[++i];
    } else if (arg == "--quick") {
      quick = true;
    } else if (arg == "--set" && i + 1 < argc) {
      run_options += " --set '" + std::string(argv[++i]) + "'";
    } else {
      std::fprintf(stderr, "usage: bench_keyframes [--work DIR] [--quick] [--set METHOD.NAME=VALUE]...\n");
      return 2;
    }
  }
  fs::create_directories(work);

  std::vector<Case> cases;
  auto simulated = [&](const std::string& name, const std::string& options) {
    const fs::path recording = work / name;
    if (!fs::exists(recording / "recording.json"))
      runOrDie(kCli + " simulate --seed 3 --format binary " + options + " --out " + quoted(recording));
    return recording;
  };
  const std::vector<std::string> towns =
      quick ? std::vector<std::string>{"suburb"} : std::vector<std::string>{"suburb", "downtown"};
  const std::vector<std::string> lidars =
      quick ? std::vector<std::string>{"vlp16"} : std::vector<std::string>{"vlp16", "hdl64"};
  for (const std::string& town : towns)
    for (const std::string& lidar : lidars)
      for (const auto& [hz, tick, frames] : {std::tuple<int, const char*, int>{2, "0.5", 60}, {1, "1", 40}}) {
        const std::string name = town + "-" + lidar + "-" + std::to_string(hz) + "hz";
        cases.push_back({name,
                         simulated(name, "--town " + town + " --lidar " + lidar + " --sensor-tick " + tick +
                                             " --frames " + std::to_string(frames)),
                         1,
                         "",
                         {},
                         {}});
      }
  const std::vector<std::pair<std::string, std::string>> decimated =
      quick ? std::vector<std::pair<std::string, std::string>>{{"suburb", "vlp16"}}
            : std::vector<std::pair<std::string, std::string>>{{"suburb", "vlp16"}, {"downtown", "hdl64"}};
  for (const auto& [town, lidar] : decimated) {
    const std::string name = town + "-" + lidar + "-10hz";
    const fs::path recording = simulated(name, "--town " + town + " --lidar " + lidar + " --frames 300");
    cases.push_back({name, recording, 1, "", {}, {}});
    for (int every : {5, 10})
      cases.push_back({name + "-every" + std::to_string(every), recording, every, name, {}, {}});
  }
  if (!quick)
    for (const auto& [mount, yaw] : {std::pair<const char*, const char*>{"", "0"}, {"-sideways", "90"}})
      for (const auto& [rate, tick, frames] :
           {std::tuple<const char*, const char*, int>{"10hz", "0", 150}, {"2hz", "0.5", 60}}) {
        const std::string name = std::string("suburb-livox-avia") + mount + "-" + rate;
        cases.push_back({name,
                         simulated(name, "--town suburb --lidar livox-avia --mount 0 0 1.8 0 0 " + std::string(yaw) +
                                             " --sensor-tick " + tick + " --frames " + std::to_string(frames)),
                         1,
                         "",
                         {},
                         {}});
      }
  if (!quick)
    for (const char* shared : {"mulran-kaist03", "hku-livox-avia"})
      if (fs::exists(kShared / shared)) cases.push_back({shared, kShared / shared, 1, "", {}, {}});

  for (Case& c : cases) registerCase(c, work, run_options);

  std::printf("Sparse keyframes: lidarloc beside pcl-gicp, ATE RMSE after se3 alignment\n\n");
  std::printf(
      "| case | frames | lidarloc ATE | pcl-gicp ATE | lidarloc / gicp | lidarloc flagged | recovered | "
      "targets |\n|---|---:|---:|---:|---:|---:|---:|---|\n");
  int met = 0, targets = 0;
  for (const Case& c : cases) {
    std::string verdict;
    ++targets;
    const bool beats = c.lidarloc.ate <= c.gicp.ate;
    met += beats;
    verdict = beats ? "<= gicp: met" : "<= gicp: MISSED";
    if (!c.decimated_from.empty()) {
      for (const Case& base : cases)
        if (base.name == c.decimated_from) {
          ++targets;
          const bool within = c.lidarloc.ate <= 2 * base.lidarloc.ate;
          met += within;
          verdict += within ? "; <= 2x 10 Hz: met" : "; <= 2x 10 Hz: MISSED";
        }
    }
    std::printf("| %s | %zu | %.3f m | %.3f m | %.2f | %zu | %zu | %s |\n", c.name.c_str(), c.lidarloc.frames,
                c.lidarloc.ate, c.gicp.ate, c.lidarloc.ate / c.gicp.ate, c.lidarloc.flagged, c.lidarloc.recovered,
                verdict.c_str());
  }
  std::printf("\ntargets met: %d of %d\n", met, targets);

  // The real keyframes again, at settings near the defaults.
  const bool any_real =
      std::any_of(cases.begin(), cases.end(), [](const Case& c) { return c.recording.parent_path() == kShared; });
  if (!any_real) return 0;
  std::string settings;
  for (const std::string& s : kNearbySettings) settings += (settings.empty() ? "" : ", ") + s;
  std::printf(
      "\nReal keyframes at nearby settings (%s): lidarloc ATE RMSE (se3)\n\n"
      "| case | defaults | min | max | <= gicp at all |\n|---|---:|---:|---:|---|\n",
      settings.c_str());
  for (const Case& c : cases) {
    if (c.recording.parent_path() != kShared) continue;
    double lo = c.lidarloc.ate, hi = c.lidarloc.ate;
    for (std::size_t i = 0; i < kNearbySettings.size(); ++i) {
      const double ate = lidarlocAte(c.recording, work, c.name + "-nearby" + std::to_string(i),
                                     run_options + " --set '" + kNearbySettings[i] + "'");
      lo = std::min(lo, ate);
      hi = std::max(hi, ate);
    }
    std::printf("| %s | %.3f m | %.3f m | %.3f m | %s |\n", c.name.c_str(), c.lidarloc.ate, lo, hi,
                hi <= c.gicp.ate ? "yes" : "NO");
  }
  return 0;
}
