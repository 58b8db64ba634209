// The lidarloc executable as a user runs it: exit codes and messages.
#include <gtest/gtest.h>

#include <fstream>

#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;

TEST(Cli, HelpAndVersion) {
  const fs::path log = test::scratchDir() / "cli";
  EXPECT_EQ(test::runCli("--help", log), 0);
  EXPECT_NE(test::readText(log.string() + ".out").find("info"), std::string::npos);
  EXPECT_EQ(test::runCli("--version", log), 0);
  EXPECT_NE(test::runCli("", log), 0);  // a subcommand is required
}

TEST(Cli, InfoOnMissingFolderFailsWithMessage) {
  const fs::path dir = test::scratchDir();
  const fs::path log = dir / "cli";
  EXPECT_EQ(test::runCli("info " + (dir / "nope").string(), log), 1);
  const std::string err = test::readText(log.string() + ".err");
  EXPECT_NE(err.find("nope"), std::string::npos) << err;
  EXPECT_NE(err.find("not found"), std::string::npos) << err;
}

TEST(Cli, InfoOnBrokenScanNamesTheFile) {
  const fs::path dir = test::scratchDir();
  fs::create_directories(dir / "scans");
  std::ofstream(dir / "scans" / "000000.bin") << "12345";
  const fs::path log = dir / "cli";
  EXPECT_EQ(test::runCli("info " + dir.string(), log), 1);
  EXPECT_NE(test::readText(log.string() + ".err").find("000000.bin"), std::string::npos);
}

// info reads the scans' headers only, unless --points asks for every point: a scan
// whose body is broken passes the first and fails the second, naming the file.
TEST(Cli, InfoReadsHeadersUnlessAskedForPoints) {
  const fs::path dir = test::scratchDir();
  fs::create_directories(dir / "scans");
  const std::string header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                             "property float z\nproperty float time\nend_header\n";
  std::ofstream(dir / "scans" / "000000.ply") << header << "1 2 3 0\n4 5 6 0\nnan 0 0 0\n";
  std::ofstream(dir / "scans" / "000001.ply") << header << "1 2 3 0\n4 5 6 0\n7 8 x 0\n";
  const fs::path log = dir / "cli";
  ASSERT_EQ(test::runCli("-q info " + dir.string(), log), 0) << test::readText(log.string() + ".err");
  const std::string out = test::readText(log.string() + ".out");
  EXPECT_NE(out.find("points/scan:  min 3, median 3, max 3 (from the headers"), std::string::npos) << out;
  EXPECT_NE(out.find("per-point times present"), std::string::npos) << out;
  EXPECT_EQ(test::runCli("-q info --points " + dir.string(), log), 1);
  EXPECT_NE(test::readText(log.string() + ".err").find("000001.ply:11: not a number"), std::string::npos)
      << test::readText(log.string() + ".err");
  std::ofstream(dir / "scans" / "000001.ply", std::ios::trunc) << header << "1 2 3 0\n";
  EXPECT_EQ(test::runCli("-q info " + dir.string(), log), 1) << "a header that promises more than the file holds";
  EXPECT_NE(test::readText(log.string() + ".err").find("000001.ply: truncated"), std::string::npos)
      << test::readText(log.string() + ".err");
}

TEST(Cli, InfoOnEverySharedFolder) {
  for (const char* name : {"mulran-kaist03", "kitti-raw-drive", "thesis-carla", "kitti-odometry-gt"}) {
    const fs::path dir = test::sharedData(name);
    if (dir.empty()) GTEST_SKIP() << "shared data absent";
    const fs::path log = test::scratchDir() / name;
    EXPECT_EQ(test::runCli("-q info " + dir.string(), log), 0) << name;
    const std::string out = test::readText(log.string() + ".out");
    EXPECT_FALSE(out.empty()) << name;
    if (std::string(name) == "thesis-carla") {
      EXPECT_NE(out.find("frames:       100"), std::string::npos) << out;
    }
    if (std::string(name) == "kitti-odometry-gt") {
      EXPECT_NE(out.find("1101 poses"), std::string::npos) << out;
    }
  }
}
