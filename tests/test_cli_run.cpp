// `lidarloc run` end to end on small scan folders made here: outputs, errors, and
// what an interrupted or failed run leaves behind.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/thesis_pairs.h"
#include "tests/registration_scene.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;
using test::StreetScene;

namespace {

// Result entries other than complete method folders (staging names, stray files).
std::vector<std::string> leftovers(const fs::path& results) {
  std::vector<std::string> names;
  if (!fs::exists(results)) return names;
  for (const auto& entry : fs::directory_iterator(results)) names.push_back(entry.path().filename().string());
  return names;
}

TEST(CliRun, WritesEveryOutputOfEveryMethod) {
  const fs::path dir = test::scratchDir();
  const std::vector<Pose> truth = test::writeScanFolder(dir / "drive", StreetScene(), 5, test::drivingMotion(0.5));
  std::ofstream(dir / "params.yaml") << "pcl-ndt:\n  max_iterations: 40\n";
  const int status = test::runCli("run " + (dir / "drive").string() + " --method pcl-icp,pcl-ndt --out " +
                                      (dir / "results").string() + " --config " + (dir / "params.yaml").string() +
                                      " --set pcl-icp.max_iterations=40",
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
  EXPECT_EQ(nlohmann::json::parse(test::readText(dir / "results/pcl-ndt/run.json"))["parameters"]["max_iterations"], 40);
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
  EXPECT_EQ(test::runCli("run " + (dir / "nowhere").string() + " --method pcl-icp --out " + (dir / "r").string(),
                         dir / "c"),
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

TEST(CliRun, InterruptedRunLeavesNoCompleteLookingOutput) {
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
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (leftovers(results).empty() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_FALSE(leftovers(results).empty()) << test::readText(dir / "cli.err");
  kill(child, SIGINT);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130) << test::readText(dir / "cli.err");
  EXPECT_NE(test::readText(dir / "cli.err").find("interrupted"), std::string::npos);
  EXPECT_TRUE(leftovers(results).empty()) << leftovers(results).front();
}

}  // namespace
