// The lidarloc executable as a user runs it: exit codes and messages.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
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

// `lidarloc` starts fast because it loads neither PCL nor the rendering layer; the
// commands that need them run in lidarloc-full, with the same command line.
TEST(Cli, TheLeanExecutableLoadsNoPclVtkOrOsmesa) {
  const fs::path log = test::scratchDir() / "cli";
  // The dynamic loader lists what it would load, as ldd does.
  const std::string list = "LD_TRACE_LOADED_OBJECTS=1 " + std::string(LIDARLOC_CLI) + " >" + log.string() + ".out";
  ASSERT_EQ(std::system(list.c_str()), 0);
  const std::string loaded = test::readText(log.string() + ".out");
  EXPECT_NE(loaded.find("libtbb"), std::string::npos) << loaded;
  for (const char* library : {"libpcl_", "libvtk", "libOSMesa", "libLLVM", "libGL"})
    EXPECT_EQ(loaded.find(library), std::string::npos) << library << " is loaded:\n" << loaded;
}

TEST(Cli, FigureCommandsAndPclMethodsRunInTheFullExecutable) {
  const fs::path dir = test::scratchDir();
  EXPECT_EQ(test::runCli("render --help", dir / "render"), 0);
  const std::string help = test::readText(dir / "render.out");
  EXPECT_NE(help.find("Usage: " + std::string(LIDARLOC_CLI) + " render"), std::string::npos) << help;
  EXPECT_NE(help.find("--gt"), std::string::npos) << help;
  // Alone, without lidarloc-full beside it, it says what is missing.
  fs::create_directories(dir / "alone");
  fs::copy_file(LIDARLOC_CLI, dir / "alone" / "lidarloc");
  const std::string alone = (dir / "alone" / "lidarloc").string();
  for (const std::string& args : {std::string("render --help"), std::string("run x -m pcl-icp --out y")}) {
    const std::string command =
        alone + " " + args + " >" + (dir / "alone.out").string() + " 2>" + (dir / "alone.err").string();
    EXPECT_EQ(WEXITSTATUS(std::system(command.c_str())), 1) << args;
    const std::string err = test::readText(dir / "alone.err");
    EXPECT_NE(err.find("needs lidarloc-full"), std::string::npos) << err;
    EXPECT_NE(err.find((dir / "alone" / "lidarloc-full").string() + " is missing"), std::string::npos) << err;
  }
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
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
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
