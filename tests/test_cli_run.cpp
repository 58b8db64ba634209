// `lidarloc run` end to end on small scan folders made here: outputs, errors, and
// what an interrupted or failed run leaves behind.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "pipeline/common/atomic_output.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/thesis_pairs.h"
#include "tests/registration_scene.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;
using test::StreetScene;

namespace {

// The entries of a results folder but its marker: method folders, staging names, stray files.
std::vector<std::string> leftovers(const fs::path& results) {
  std::vector<std::string> names;
  if (!fs::exists(results)) return names;
  for (const auto& entry : fs::directory_iterator(results))
    if (entry.path().filename() != kOutputMarker) names.push_back(entry.path().filename().string());
  return names;
}

bool staged(const fs::path& results) {
  for (const std::string& name : leftovers(results))
    if (name.find(".partial-") != std::string::npos) return true;
  return false;
}

// Every file under dir with its contents, to show that a refused command touched nothing.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    files[entry.path().lexically_relative(dir).string()] = entry.is_regular_file() ? test::readText(entry.path()) : "/";
  return files;
}

TEST(CliRun, WritesEveryOutputOfEveryMethod) {
  const fs::path dir = test::scratchDir();
  const std::vector<Pose> truth = test::writeScanFolder(dir / "drive", StreetScene(), 5, test::drivingMotion(0.5));
  std::ofstream(dir / "params.yaml") << "pcl-ndt:\n  max_iterations: 40\n";
  const int status =
      test::runCli("run " + (dir / "drive").string() + " --method pcl-icp,pcl-ndt --out " + (dir / "results").string() +
                       " --config " + (dir / "params.yaml").string() + " --set pcl-icp.max_iterations=40",
                   dir / "cli");
  ASSERT_EQ(status, 0) << test::readText(dir / "cli.err");
  for (const char* method : {"pcl-icp", "pcl-ndt"}) {
    const fs::path out = dir / "results" / method;
    const std::vector<Pose> poses = readKittiPoses(out / "poses_kitti.txt");
    ASSERT_EQ(poses.size(), truth.size());
    for (std::size_t i = 1; i < poses.size(); ++i)
      EXPECT_LT(test::translationError(poses[i - 1].inverse() * poses[i], truth[i - 1].inverse() * truth[i]), 0.05)
          << method << " frame " << i;
    EXPECT_EQ(readTumPoses(out / "poses_tum.txt").size(), truth.size());
    EXPECT_EQ(readThesisPairFolder(out / "pairs").size(), truth.size() - 1);
    EXPECT_TRUE(fs::exists(out / "frames.csv"));
    const nlohmann::json info = nlohmann::json::parse(test::readText(out / "run.json"));
    EXPECT_EQ(info["totals"]["frames"], truth.size());
  }
  EXPECT_EQ(nlohmann::json::parse(test::readText(dir / "results/pcl-ndt/run.json"))["parameters"]["max_iterations"],
            40);
  EXPECT_EQ(leftovers(dir / "results").size(), 2u);
  EXPECT_NE(test::readText(dir / "cli.out").find("pcl-ndt"), std::string::npos);
}

TEST(CliRun, BadArgumentsFailWithAClearMessage) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 2, test::drivingMotion(0.5));
  const std::string base = "run " + (dir / "drive").string() + " --out " + (dir / "results").string();
  EXPECT_EQ(test::runCli(base + " --method kiss-icp", dir / "a"), 1);
  EXPECT_NE(test::readText(dir / "a.err").find("unknown registration method 'kiss-icp'"), std::string::npos);
  EXPECT_EQ(test::runCli(base + " --method pcl-icp --set pcl-icp.iterations=3", dir / "b"), 1);
  EXPECT_NE(test::readText(dir / "b.err").find("unknown parameter 'iterations'"), std::string::npos);
  EXPECT_EQ(
      test::runCli("run " + (dir / "nowhere").string() + " --method pcl-icp --out " + (dir / "r").string(), dir / "c"),
      1);
  EXPECT_NE(test::readText(dir / "c.err").find("nowhere"), std::string::npos);
  EXPECT_TRUE(leftovers(dir / "results").empty());
}

TEST(CliRun, FailedRunLeavesNoOutput) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 5, test::drivingMotion(0.5));
  std::ofstream(dir / "drive" / "000003.ply", std::ios::trunc) << "ply\nformat ascii 1.0\nelement vertex 3\n";
  const int status = test::runCli(
      "run " + (dir / "drive").string() + " --method pcl-icp --out " + (dir / "results").string(), dir / "cli");
  EXPECT_EQ(status, 1);
  EXPECT_NE(test::readText(dir / "cli.err").find("000003.ply"), std::string::npos) << test::readText(dir / "cli.err");
  EXPECT_TRUE(leftovers(dir / "results").empty());
}

// Runs `lidarloc run` on a 40-frame drive, sends `signals` SIGINTs once its result
// folders are staged, and checks that nothing that looks like output is left.
void interruptRun(int signals) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 40, test::drivingMotion(0.02));
  const fs::path results = dir / "results";
  const std::string out = (dir / "cli.out").string(), err = (dir / "cli.err").string();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::freopen(out.c_str(), "w", stdout);
    std::freopen(err.c_str(), "w", stderr);
    execl(LIDARLOC_CLI, LIDARLOC_CLI, "run", (dir / "drive").c_str(), "--method", "thesis-icp,pcl-icp", "--out",
          results.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Interrupt once the run has set up its (staging) result folders.
  // The first sighting counts: a second look can race with the run moving its folders.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  bool seen = false;
  while (!(seen = staged(results)) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(seen) << test::readText(dir / "cli.err");
  // Signals sent together are merged by the kernel: the later ones come once the first
  // was handled, while the run is stopping (thesis-icp finishes the frame it is in).
  for (int i = 0; i < signals; ++i) {
    if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    kill(child, SIGINT);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130) << test::readText(dir / "cli.err");
  EXPECT_NE(test::readText(dir / "cli.err").find("interrupted: nothing written"), std::string::npos)
      << test::readText(dir / "cli.err");
  EXPECT_FALSE(fs::exists(results)) << "the results folder this run created is gone, with its staging folders";
}

// Runs the CLI under GNU timeout, which sends SIGINT after `seconds` (and SIGKILL 10 s
// later, so that a command that ignores the interrupt fails the test instead of
// hanging it); expects exit code 130 soon after, with "interrupted: nothing written".
void interruptCliAfter(int seconds, const std::string& args, const fs::path& log_prefix) {
  const auto begin = std::chrono::steady_clock::now();
  const std::string err = log_prefix.string() + ".err";
  const std::string command = "timeout --preserve-status -k 10 -s INT " + std::to_string(seconds) + " " +
                              std::string(LIDARLOC_CLI) + " " + args + " >" + log_prefix.string() + ".out 2>" + err;
  const int status = std::system(command.c_str());
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_EQ(WEXITSTATUS(status), 130) << test::readText(err);
  EXPECT_LT(elapsed, seconds + 8.0);
  EXPECT_NE(test::readText(err).find("interrupted: nothing written"), std::string::npos) << test::readText(err);
}

TEST(CliRun, InterruptedRunLeavesNoCompleteLookingOutput) { interruptRun(1); }
// GNU `timeout -s INT` signals the process and its group: two signals at once.
TEST(CliRun, SecondInterruptDuringCleanUpLeavesNothingEither) { interruptRun(2); }

TEST(CliOutput, RefusedOutputsTouchNothing) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "data/drive", StreetScene(), 3, test::drivingMotion(0.5));
  const std::string drive = (dir / "data/drive").string();
  ASSERT_EQ(test::runCli("run " + drive + " --method pcl-icp --out " + (dir / "data/results").string(), dir / "run"), 0)
      << test::readText(dir / "run.err");
  std::ofstream(dir / "data/notes.txt") << "my notes\n";
  fs::create_directories(dir / "data/thesis");
  std::ofstream(dir / "data/thesis/chapter.tex") << "years of work\n";
  const auto before = snapshot(dir / "data");
  const std::string results = (dir / "data/results").string();
  const std::string eval = "eval " + results + " --gt " + drive;
  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {eval + " --out " + (dir / "data").string(), "contains " + results},
      {eval + " --out " + (dir / "data/notes.txt").string(), "a file of that name exists"},
      {eval + " --out " + drive + " --force", "is an input of this command"},
      {eval + " --out " + results, "is an input of this command"},
      {eval + " --out " + (dir / "data/thesis").string(), "not written by lidarloc"},
      {"render --gt " + drive + " --out " + drive, "is an input of this command"},
      {"report " + results + " --gt " + drive + " --out " + results, "is an input of this command"},
      {"simulate --frames 2 --out " + (dir / "data/thesis").string(), "chapter.tex"},
      {"simulate --frames 2 --out /", "root folder"},
      {"run " + drive + " --method pcl-icp --out " + (dir / "data").string(), "contains " + drive},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path log = dir / ("case" + std::to_string(i));
    EXPECT_EQ(test::runCli(cases[i].args, log), 1) << cases[i].args;
    const std::string err = test::readText(log.string() + ".err");
    EXPECT_NE(err.find(cases[i].expected), std::string::npos) << cases[i].args << "\n" << err;
    EXPECT_EQ(snapshot(dir / "data"), before) << cases[i].args;
  }
  // From inside the working folder: '.' and '..' are refused too.
  const std::string from_data = "cd " + (dir / "data").string() + " && " + LIDARLOC_CLI + " ";
  for (const char* out : {".", "..", "./"}) {
    const std::string command = from_data + "eval results --gt drive --out " + out + " >/dev/null 2>&1";
    const int status = std::system(command.c_str());
    EXPECT_EQ(WEXITSTATUS(status), 1) << out;
  }
  EXPECT_EQ(snapshot(dir / "data"), before);
}

TEST(CliOutput, RunReplacesOnlyWhatItWrote) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 3, test::drivingMotion(0.5));
  const std::string run = "run " + (dir / "drive").string() + " --method pcl-icp --out " + (dir / "results").string();
  ASSERT_EQ(test::runCli(run, dir / "first"), 0) << test::readText(dir / "first.err");
  std::ofstream(dir / "results/my-notes.txt") << "beside the method folders\n";
  ASSERT_EQ(test::runCli(run, dir / "second"), 0) << test::readText(dir / "second.err");
  EXPECT_EQ(test::readText(dir / "results/my-notes.txt"), "beside the method folders\n");

  std::ofstream(dir / "results/pcl-icp/analysis.txt") << "inside a method folder\n";
  EXPECT_EQ(test::runCli(run, dir / "third"), 1);
  EXPECT_NE(test::readText(dir / "third.err").find("analysis.txt"), std::string::npos);
  EXPECT_EQ(test::readText(dir / "results/pcl-icp/analysis.txt"), "inside a method folder\n");
  EXPECT_EQ(readKittiPoses(dir / "results/pcl-icp/poses_kitti.txt").size(), 3u);
}

TEST(CliRun, OutOfRangeArgumentsGetReadableMessages) {
  const fs::path dir = test::scratchDir();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"simulate --frames 0 --out " + (dir / "sim").string(), "--frames: Value 0 not in range 1 to 100000"},
      {"run " + dir.string() + " --method pcl-icp --out " + (dir / "r").string() + " --max-frames -1",
       "--max-frames: Value -1 not in range"},
      {"eval a --gt b --t-max-diff -0.5", "--t-max-diff: Value -0.5 not in range"},
      {"run " + dir.string() + " --method pcl-icp --out " + (dir / "r").string() +
           " --set plausibility.min_inlier_ratio=2",
       "plausibility.min_inlier_ratio: 2 is outside its range [0, 1]"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path log = dir / ("case" + std::to_string(i));
    EXPECT_NE(test::runCli(cases[i].first, log), 0) << cases[i].first;
    const std::string err = test::readText(log.string() + ".err");
    EXPECT_NE(err.find(cases[i].second), std::string::npos) << cases[i].first << "\n" << err;
    EXPECT_LT(err.size(), 400u) << err;
  }
  EXPECT_FALSE(fs::exists(dir / "sim"));
  EXPECT_FALSE(fs::exists(dir / "r"));
}
// A recording whose path is not valid UTF-8 (possible on Linux file systems): the
// finished run is written, run.json included (with U+FFFD in the path).
TEST(CliRun, PathsThatAreNotUtf8DoNotLoseAFinishedRun) {
  const fs::path dir = test::scratchDir();
  const fs::path drive = dir / "drive-\xff\xfe";
  test::writeScanFolder(drive, StreetScene(), 3, test::drivingMotion(0.5));
  const int status = test::runCli(
      "run '" + drive.string() + "' --method pcl-icp --out '" + (dir / "results-\xff").string() + "'", dir / "cli");
  ASSERT_EQ(status, 0) << test::readText(dir / "cli.err");
  const nlohmann::json info = nlohmann::json::parse(test::readText(dir / "results-\xff/pcl-icp/run.json"));
  EXPECT_NE(info["recording"]["path"].get<std::string>().find("drive-\xef\xbf\xbd"), std::string::npos);
  EXPECT_EQ(readKittiPoses(dir / "results-\xff/pcl-icp/poses_kitti.txt").size(), 3u);
}

// Long planning before the first frame (a 1000 km route) stops on Ctrl-C too.
TEST(CliRun, SimulatorPlanningStopsOnInterrupt) {
  const fs::path dir = test::scratchDir();
  interruptCliAfter(2, "simulate --route-length 1000000 --out " + (dir / "sim").string(), dir / "cli");
  EXPECT_FALSE(fs::exists(dir / "sim"));
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find(".partial-"), std::string::npos) << entry.path();
}
// PCL's NDT and ICP asked for a billion tiny steps run for hours inside one align();
// Ctrl-C still ends them at once.
TEST(CliRun, InterruptStopsALongPclRegistration) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 12, test::drivingMotion(0.5));
  const std::string run = "run " + (dir / "drive").string() + " --out " + (dir / "results").string();
  // The most iterations the parameters' ranges allow, and convergence thresholds no
  // step reaches: seconds a frame.
  interruptCliAfter(3,
                    run + " --method pcl-ndt --set pcl-ndt.max_iterations=10000 --set pcl-ndt.step_size=0.0001" +
                        " --set pcl-ndt.transformation_epsilon=1e-300",
                    dir / "ndt");
  EXPECT_FALSE(fs::exists(dir / "results"));
  interruptCliAfter(3,
                    run + " --method pcl-icp --set pcl-icp.max_iterations=10000" +
                        " --set pcl-icp.transformation_epsilon=1e-300 --set pcl-icp.euclidean_fitness_epsilon=1e-300",
                    dir / "icp");
  EXPECT_FALSE(fs::exists(dir / "results"));
}
}  // namespace

TEST(CliBench, SpeedAndEndToEndTablesGiveRatesAndRatios) {
  const fs::path dir = test::scratchDir();
  const std::string drive = (dir / "drive").string();
  test::writeScanFolder(dir / "drive", StreetScene(), 6, test::drivingMotion(0.5));
  ASSERT_EQ(test::runCli("bench -m lidarloc,pcl-icp --kitti " + drive + " --mulran " + drive + " --end-to-end " + drive,
                         dir / "bench"),
            0)
      << test::readText(dir / "bench.err");
  const std::string out = test::readText(dir / "bench.out");
  auto rowNumbers = [&](std::size_t table, const std::string& method, std::size_t pairs) {
    const std::size_t row = out.find("\n| " + method + " | " + std::to_string(pairs) + " |", table);
    EXPECT_NE(row, std::string::npos) << out;
    std::vector<double> numbers;
    if (row == std::string::npos) return numbers;
    std::istringstream cells(out.substr(row + 1, out.find('\n', row + 1) - row - 1));
    std::string cell;
    while (std::getline(cells, cell, '|'))
      if (cell.find_first_of("0123456789") != std::string::npos) numbers.push_back(std::stod(cell));
    return numbers;
  };

  // | method | pairs | median ms | mean ms | Hz | x fastest | points used | flagged |
  const std::size_t speed = out.find("### Speed: " + drive);
  ASSERT_NE(speed, std::string::npos) << out;
  const std::vector<double> lidarloc = rowNumbers(speed, "lidarloc", 5), icp = rowNumbers(speed, "pcl-icp", 5);
  ASSERT_EQ(lidarloc.size(), 7u);
  ASSERT_EQ(icp.size(), 7u);
  const double fastest = std::min(lidarloc[1], icp[1]);
  // Medians are printed to 0.05 ms and ratios to 0.05: the ratio of the printed medians
  // is off by up to the sum of their relative roundings.
  for (const std::vector<double>* row : {&lidarloc, &icp}) {
    const double ratio = (*row)[1] / fastest;
    EXPECT_NEAR((*row)[4], ratio, 0.051 + ratio * (0.05 / fastest + 0.05 / (*row)[1]));
  }
  EXPECT_DOUBLE_EQ(std::min(lidarloc[4], icp[4]), 1.0);

  const std::size_t table = out.find("### End to end: " + drive);
  ASSERT_NE(table, std::string::npos) << out;
  for (const char* method : {"lidarloc", "pcl-icp"}) {
    // | method | frames | reading alone | registration alone | reading between | read ahead | ratio |
    const std::vector<double> numbers = rowNumbers(table, method, 6);
    ASSERT_EQ(numbers.size(), 6u) << method;
    for (double n : numbers) EXPECT_GT(n, 0.0) << method;
    // read ahead / registration is the read-ahead rate over the registration rate
    EXPECT_NEAR(numbers[5], numbers[4] / numbers[2], 0.01 + 0.01 * numbers[5]) << method;
  }
}
