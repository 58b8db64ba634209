// The cost of `lidarloc sweep` beyond its cells' own commands: N cells (one recording,
// N parameter values of lidarloc) run by hand (`lidarloc run` then `lidarloc eval`, each
// cell in turn) and by a sweep with --jobs 1, side by side, in turn, three times. Prints
// one table: the wall time of each, and the overhead per cell, (sweep - by hand) / N,
// which takes in the plan, the hashing, the bookkeeping, the staging and the summary.
// Target (issue 29): at most 0.3 s a cell. With --slurm, a third column: the same plan
// through the Slurm engine (--jobs 1: a task at a time), on the cluster SLURM_CONF names
// (tests/slurm/cluster.sh starts one on this machine); its overhead takes in the
// scheduler's latency.
//
//   bench_sweep [--work DIR] [--cells N] [--frames F] [--slurm]
//     --work    where the recording, the results and the sweeps go (default: under the build)
//     --cells   cells per sweep (default 20)
//     --frames  frames of the simulated recording (default 10)
//     --slurm   also through the Slurm engine
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kCli = LIDARLOC_CLI;

void runOrDie(const std::string& command) {
  if (std::system((command + " > /dev/null 2>&1").c_str()) != 0) {
    std::fprintf(stderr, "bench_sweep: failed: %s\n", command.c_str());
    std::exit(1);
  }
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

double secondsOf(const std::string& command) {
  const auto begin = std::chrono::steady_clock::now();
  runOrDie(command);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
}

// The i-th cell's parameter value: distinct voxel sizes in lidarloc's documented range.
std::string voxelSize(int i) {
  char text[16];
  std::snprintf(text, sizeof text, "%.2f", 0.5 + 0.05 * i);
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path work = fs::path(LIDARLOC_BENCH_BINARY_DIR) / "bench_sweep-work";
  int cells = 20, frames = 10;
  bool slurm = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--work" && i + 1 < argc) {
      work = argv[++i];
    } else if (arg == "--cells" && i + 1 < argc) {
      cells = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--frames" && i + 1 < argc) {
      frames = std::max(2, std::atoi(argv[++i]));
    } else if (arg == "--slurm") {
      slurm = true;
    } else {
      std::fprintf(stderr, "usage: bench_sweep [--work DIR] [--cells N] [--frames F] [--slurm]\n");
      return 2;
    }
  }
  fs::remove_all(work);
  fs::create_directories(work);
  const fs::path recording = work / "recording";
  std::fprintf(stderr, "bench_sweep: simulating %d frames\n", frames);
  runOrDie(kCli + " -q simulate --town suburb --lidar vlp16 --frames " + std::to_string(frames) + " --out " +
           quoted(recording));
  {
    std::ofstream plan(work / "plan.yaml");
    plan << "recordings:\n  - path: " << recording.string() << "\nmethods:\n  lidarloc: {voxel_size: [";
    for (int i = 0; i < cells; ++i) plan << (i ? ", " : "") << voxelSize(i);
    plan << "]}\n";
  }

  if (slurm)
    std::printf(
        "| run | cells | by hand [s] | sweep [s] | overhead per cell [s] | Slurm sweep [s] | Slurm overhead "
        "per cell [s] |\n|---|---:|---:|---:|---:|---:|---:|\n");
  else
    std::printf("| run | cells | by hand [s] | sweep [s] | overhead per cell [s] |\n|---|---:|---:|---:|---:|\n");
  double worst = 0;
  for (int round = 1; round <= 3; ++round) {
    std::fprintf(stderr, "bench_sweep: round %d of 3\n", round);
    double by_hand = 0;
    for (int i = 0; i < cells; ++i) {
      const fs::path cell = work / ("hand-" + std::to_string(i));
      by_hand += secondsOf(kCli + " -q run " + quoted(recording) + " --method lidarloc --set lidarloc.voxel_size=" +
                           voxelSize(i) + " --out " + quoted(cell / "results") + " --force");
      by_hand += secondsOf(kCli + " -q eval " + quoted(cell / "results") + " --gt " + quoted(recording) + " --out " +
                           quoted(cell / "eval") + " --force");
    }
    const fs::path sweep = work / ("sweep-" + std::to_string(round));
    const double swept =
        secondsOf(kCli + " -q sweep " + quoted(work / "plan.yaml") + " --jobs 1 --out " + quoted(sweep));
    const double overhead = (swept - by_hand) / cells;
    worst = std::max(worst, overhead);
    std::printf("| %d | %d | %.2f | %.2f | %.3f |", round, cells, by_hand, swept, overhead);
    if (slurm) {
      const double on_slurm =
          secondsOf(kCli + " -q sweep " + quoted(work / "plan.yaml") + " --engine slurm --jobs 1 --out " +
                    quoted(work / ("slurm-" + std::to_string(round))));
      std::printf(" %.2f | %.3f |", on_slurm, (on_slurm - by_hand) / cells);
    }
    std::printf("\n");
  }
  std::printf("\nWorst overhead per cell of the local engine %.3f s (target: at most 0.3 s): %s\n", worst,
              worst <= 0.3 ? "met" : "MISSED");
  return 0;
}
