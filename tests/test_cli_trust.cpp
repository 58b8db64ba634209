// What a hostile or unlucky user can do to lidarloc's outputs and inputs: outputs over
// inputs found indirectly or through links, '..' in --out, special files where a text
// file belongs, a full disk during the commit, and a SIGKILL at each rename of a
// replace. Each case checks the refusal's message and that nothing changed on disk.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "tests/registration_scene.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;
using test::StreetScene;

namespace {

// Every file and folder under dir (links as links) with its contents.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = it->path().lexically_relative(dir).string();
    if (it->is_symlink())
      files[rel] = "-> " + fs::read_symlink(it->path()).string();
    else
      files[rel] = it->is_regular_file() ? test::readText(it->path()) : "/";
  }
  return files;
}

int shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string cli() { return LIDARLOC_CLI; }

struct Refusal {
  std::string args, expected;
};

// Each command exits 1 naming `expected`, and `watched` is unchanged.
void expectRefused(const std::vector<Refusal>& cases, const fs::path& watched, const fs::path& logs) {
  const auto before = snapshot(watched);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path log = logs / ("refused" + std::to_string(i));
    EXPECT_EQ(test::runCli(cases[i].args, log), 1) << cases[i].args << "\n" << test::readText(log.string() + ".err");
    const std::string err = test::readText(log.string() + ".err");
    EXPECT_NE(err.find(cases[i].expected), std::string::npos) << cases[i].args << "\n" << err;
    EXPECT_EQ(snapshot(watched), before) << cases[i].args;
  }
}

// Folders and files left by an interrupted command beside `target`.
std::vector<std::string> leftoversBeside(const fs::path& target) {
  std::vector<std::string> names;
  const std::string stem = target.filename().string();
  for (const auto& entry : fs::directory_iterator(target.parent_path())) {
    const std::string name = entry.path().filename().string();
    if (name != stem && name.rfind(stem, 0) == 0) names.push_back(name);
  }
  return names;
}

}  // namespace

// Inputs a command finds by itself (the method folders of a results folder, the map a
// localization's run.json names) are as protected as those on its command line.
TEST(CliTrust, OutputsMayNotReplaceInputsFoundInsideOtherInputs) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "data/drive", StreetScene(), 4, test::drivingMotion(0.5));
  const std::string drive = (dir / "data/drive").string(), results = (dir / "data/results").string();
  ASSERT_EQ(test::runCli("-q run " + drive + " -m lidarloc --out " + results, dir / "run"), 0)
      << test::readText(dir / "run.err");
  ASSERT_EQ(test::runCli("-q map " + drive + " --out " + (dir / "data/map").string(), dir / "map"), 0)
      << test::readText(dir / "map.err");
  ASSERT_EQ(test::runCli("-q localize " + drive + " --map " + (dir / "data/map").string() + " --out " +
                             (dir / "data/lres").string(),
                         dir / "localize"),
            0)
      << test::readText(dir / "localize.err");
  expectRefused(
      {
          {"report " + results + " --gt " + drive + " --out " + results + "/lidarloc", "an input of this command"},
          {"eval " + results + " --gt " + drive + " --out " + results + "/lidarloc --force", "an input"},
          {"report " + (dir / "data/lres").string() + " --gt " + drive + " --out " + (dir / "data/map").string(),
           "map"},
      },
      dir / "data", dir);
  // A new output inside an input replaces nothing that was read: allowed.
  EXPECT_EQ(test::runCli("-q eval " + results + " --gt " + drive + " --out " + results + "/eval", dir / "inside"), 0)
      << test::readText(dir / "inside.err");
}

// An input reached through a symbolic link is protected by its real path.
TEST(CliTrust, InputsReachedThroughLinksAreProtected) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "data/drive", StreetScene(), 3, test::drivingMotion(0.5));
  ASSERT_EQ(test::runCli(
                "-q run " + (dir / "data/drive").string() + " -m lidarloc --out " + (dir / "data/old-results").string(),
                dir / "run"),
            0);
  // A recording whose poses are another folder's, through a link, and one whose scan
  // folder is a link into a results folder's parent.
  fs::create_directories(dir / "data/combo/scans");
  for (const auto& entry : fs::directory_iterator(dir / "data/drive"))
    if (entry.path().extension() == ".ply")
      fs::create_symlink(entry.path(), dir / "data/combo/scans" / entry.path().filename());
  fs::create_symlink(dir / "data/old-results/lidarloc/poses_kitti.txt", dir / "data/combo/poses.txt");
  const std::string combo = (dir / "data/combo").string();
  expectRefused(
      {
          {"map " + combo + " --out " + (dir / "data/old-results").string() + " --force", "old-results"},
          {"map " + combo + " --out " + (dir / "data/old-results/lidarloc").string() + " --force", "poses_kitti.txt"},
          {"run " + combo + " -m lidarloc --out " + (dir / "data").string(), "contains"},
      },
      dir / "data", dir);

  // The same folder under another name (a bind mount): by device and inode.
  if (shell("unshare -m true 2>/dev/null") != 0) return;
  fs::create_directories(dir / "mirror");
  const std::string script = "mount --bind " + (dir / "data/old-results").string() + " " + (dir / "mirror").string() +
                             " || exit 77; " + cli() + " map " + combo + " --force --out " + (dir / "mirror").string() +
                             " 2>" + (dir / "bind.err").string();
  const int status = shell("unshare -m sh -c '" + script + "'");
  if (status == 77) return;
  EXPECT_EQ(status, 1) << test::readText(dir / "bind.err");
  EXPECT_NE(test::readText(dir / "bind.err").find("an input of this command (as "), std::string::npos)
      << test::readText(dir / "bind.err");
  EXPECT_EQ(test::readText(dir / "bind.err").find("accumulating"), std::string::npos) << "refused before the work";
  EXPECT_TRUE(fs::exists(dir / "data/old-results/lidarloc/poses_kitti.txt"));
}

// --out with '..' in it is the folder it names: replaced whole, nothing left beside it;
// and one that names an input that way is refused before any work (no folder made).
TEST(CliTrust, DotDotInOutIsNormalizedFirst) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 3, test::drivingMotion(0.5));
  for (const std::string out : {"sim/../sim", "sim/./../sim/"}) {
    const std::string simulate = "-q simulate --frames 2 --lidar carla-default --out " + (dir / out).string();
    ASSERT_EQ(test::runCli(simulate, dir / "log"), 0) << test::readText(dir / "log.err");
    EXPECT_TRUE(fs::exists(dir / "sim/recording.json"));
    EXPECT_EQ(leftoversBeside(dir / "sim"), std::vector<std::string>{});
  }
  EXPECT_EQ(test::runCli("-q map " + (dir / "drive").string() + " --force --out " + (dir / "nothing/../drive").string(),
                         dir / "map"),
            1);
  EXPECT_NE(test::readText(dir / "map.err").find("is an input"), std::string::npos) << test::readText(dir / "map.err");
  EXPECT_FALSE(fs::exists(dir / "nothing")) << "refused before anything was made";
}

// FIFOs, devices and links to them, where lidarloc expects a text file or a scan, are
// errors that name them, at once (no read of /dev/zero, no wait on a FIFO).
TEST(CliTrust, SpecialFilesAreRefusedNamingThem) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 3, test::drivingMotion(0.5));
  fs::copy(dir / "drive", dir / "fifo-poses", fs::copy_options::recursive);
  fs::remove(dir / "fifo-poses/poses.txt");
  ASSERT_EQ(::mkfifo((dir / "fifo-poses/poses.txt").c_str(), 0644), 0);
  fs::copy(dir / "drive", dir / "fifo-scan", fs::copy_options::recursive);
  ASSERT_EQ(::mkfifo((dir / "fifo-scan/000003.ply").c_str(), 0644), 0);
  fs::create_symlink("/dev/zero", dir / "zero.yaml");
  fs::create_symlink("/dev/zero", dir / "zero-gt.txt");
  const std::string run = "run " + (dir / "drive").string() + " -m lidarloc --out " + (dir / "r").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"info " + (dir / "fifo-poses").string(), "fifo-poses/poses.txt: is a FIFO"},
      {"info " + (dir / "fifo-scan").string(), "000003.ply: is a FIFO"},
      {run + " --config " + (dir / "zero.yaml").string(), "zero.yaml: is a character device"},
      {"eval " + (dir / "drive/poses.txt").string() + " --gt " + (dir / "zero-gt.txt").string(), "zero-gt.txt"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path log = dir / ("case" + std::to_string(i));
    // GNU timeout ends a command that would wait on the FIFO: exit 124 fails the test.
    const int status = shell("timeout -s KILL 20 " + cli() + " " + cases[i].first + " >" + log.string() + ".out 2>" +
                             log.string() + ".err");
    EXPECT_EQ(status, 1) << cases[i].first;
    EXPECT_NE(test::readText(log.string() + ".err").find(cases[i].second), std::string::npos)
        << cases[i].first << "\n"
        << test::readText(log.string() + ".err");
  }
  EXPECT_FALSE(fs::exists(dir / "r"));
}

// A full disk while the commit writes its marker: the command fails naming the file,
// the old output is as it was, and the next command may replace it.
TEST(CliTrust, AFullDiskWhileTheMarkerIsWrittenKeepsTheOldOutput) {
  if (shell("unshare -m true 2>/dev/null") != 0) GTEST_SKIP() << "no mount namespace here (unshare -m)";
  const fs::path dir = test::scratchDir();
  const std::string disk = (dir / "disk").string();
  fs::create_directories(disk);
  // In a mount namespace of its own, on a 4 MiB tmpfs: a first simulation; then a filler
  // that leaves free exactly the pages the same simulation's files take (and one for
  // its staging marker), so that the second one fails on its output marker, the last
  // file of the commit.
  const std::string simulate = cli() + " -q simulate --frames 2 --lidar carla-default --out sim";
  const std::string script = "mount -t tmpfs -o size=4m tmpfs " + disk + " || exit 77; cd " + disk + "; " + simulate +
                             " >first.log 2>&1 || { echo first failed; cat first.log; exit 2; }; cp -a sim sim-before; "
                             "pages=$(find sim -type f ! -name .lidarloc-output.json -printf '%s\\n' | "
                             "awk '{p += int(($1 + 4095) / 4096)} END {print p}'); "
                             "avail=$(df --output=avail -B4096 . | tail -1); "
                             "dd if=/dev/zero of=filler bs=4096 count=$((avail - pages - 1)) 2>/dev/null; " +
                             simulate + " >second.log 2>&1; echo \"second=$?\"; cat second.log; " +
                             "diff -r sim sim-before >/dev/null && echo same-as-before; ls -a; rm -f filler; " +
                             simulate + " >third.log 2>&1; echo \"third=$?\"; cat third.log";
  std::ofstream(dir / "full-disk.sh") << script << "\n";
  const fs::path log = dir / "log.txt";
  const int status = shell("unshare -m sh " + (dir / "full-disk.sh").string() + " >" + log.string() + " 2>&1");
  if (status == 77) GTEST_SKIP() << "cannot mount a tmpfs here";
  const std::string out = test::readText(log);
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("second=1"), std::string::npos) << out;
  EXPECT_NE(out.find(".lidarloc-output.json"), std::string::npos) << out;
  EXPECT_NE(out.find("No space left on device"), std::string::npos) << out;
  EXPECT_NE(out.find("same-as-before"), std::string::npos) << out;
  EXPECT_EQ(out.find("\nsim.partial-"), std::string::npos) << "nothing staged is left\n" << out;
  EXPECT_NE(out.find("third=0"), std::string::npos) << out;
}

// SIGKILL at each rename of a replace, and at each removal after them (strace injects
// it as the call is entered): the next command on that --out finishes the swap or restores the old output and says
// which; readers never take what was left for results; a user's folder that merely
// looks like a staging folder is never removed.
TEST(CliTrust, AKillAtEveryRenameOfAReplaceIsRecovered) {
  if (shell("strace -o /dev/null true 2>/dev/null") != 0) GTEST_SKIP() << "strace cannot trace here";
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 3, test::drivingMotion(0.5));
  const std::string drive = (dir / "drive").string(), results = (dir / "results").string();
  const std::string run = cli() + " -q run " + drive + " -m lidarloc --out " + results;
  ASSERT_EQ(shell(run + " 2>/dev/null"), 0);
  // A user's folder with a staging folder's name.
  fs::create_directories(dir / "results/lidarloc.partial-1");
  std::ofstream(dir / "results/lidarloc.partial-1/mine.txt") << "mine\n";
  // How many renames and removals a replace makes.
  const std::string calls = "rename,renameat,renameat2,unlink,unlinkat,rmdir";
  const fs::path trace = dir / "trace.txt";
  ASSERT_EQ(shell("strace -f -qq -e trace=" + calls + " -o " + trace.string() + " " + run), 0);
  // strace counts each call by name: the k-th rename is "rename:when=k".
  std::vector<std::pair<std::string, std::size_t>> kill_points;
  std::map<std::string, std::size_t> per_call;
  {
    std::ifstream in(trace);
    const std::regex call(R"(^\d+\s+(\w+)\()");
    std::smatch m;
    for (std::string line; std::getline(in, line);)
      if (std::regex_search(line, m, call)) kill_points.emplace_back(m[1], ++per_call[m[1]]);
  }
  ASSERT_GE(per_call["rename"] + per_call["renameat"] + per_call["renameat2"], 4u);
  std::size_t finished = 0, restored = 0;
  for (const auto& [name, k] : kill_points) {
    SCOPED_TRACE("killed at " + name + " number " + std::to_string(k));
    const int killed = shell("strace -f -qq -o /dev/null -e trace=" + name + " -e inject=" + name +
                             ":signal=KILL:when=" + std::to_string(k) + " " + run + " 2>/dev/null");
    EXPECT_NE(killed, 0);
    // A reader of the results folder sees one method, whatever was left.
    // A reader of the results folder takes nothing left behind for results: it finds
    // the one method, or (killed between the renames) none.
    const fs::path eval_log = dir / ("eval" + std::to_string(k));
    const int evaluated = test::runCli("-q eval " + results + " --gt " + drive, eval_log);
    const std::string eval_err = test::readText(eval_log.string() + ".err");
    EXPECT_TRUE(evaluated == 0 || eval_err.find("no estimates here") != std::string::npos) << eval_err;
    EXPECT_EQ(test::readText(eval_log.string() + ".out").find("lidarloc."), std::string::npos);
    // The next command on that output.
    const fs::path next = dir / ("next" + std::to_string(k));
    ASSERT_EQ(test::runCli("run " + drive + " -m lidarloc --out " + results, next), 0)
        << test::readText(next.string() + ".err");
    const std::string said = test::readText(next.string() + ".err");
    finished += said.find("finished its replacement") != std::string::npos;
    restored += said.find("the old output is restored") != std::string::npos;
    EXPECT_TRUE(fs::exists(dir / "results/lidarloc/poses_kitti.txt"));
    std::vector<std::string> left = leftoversBeside(dir / "results/lidarloc");
    EXPECT_EQ(left, std::vector<std::string>{"lidarloc.partial-1"});
  }
  EXPECT_GE(finished, 1u) << "no kill fell after the new output was in place";
  EXPECT_GE(restored, 1u) << "no kill fell between the renames";
  EXPECT_EQ(test::readText(dir / "results/lidarloc.partial-1/mine.txt"), "mine\n");
}

// Every numeric parameter has a documented range the hardware and the algorithm can
// honour: a value outside it is refused before any work, naming the parameter.
TEST(CliTrust, ParametersOutsideTheirDocumentedRangesAreRefused) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 3, test::drivingMotion(0.5));
  const std::string drive = (dir / "drive").string();
  ASSERT_EQ(test::runCli("-q map " + drive + " --out " + (dir / "map").string(), dir / "map"), 0);
  const std::string run = "run " + drive + " --out " + (dir / "r").string();
  const std::string localize =
      "localize " + drive + " --map " + (dir / "map").string() + " --out " + (dir / "l").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {run + " -m pcl-icp-plane --set pcl-icp-plane.normal_threads=65536", "pcl-icp-plane.normal_threads: 65536"},
      {run + " -m lidarloc --set lidarloc.max_iterations=2147483647", "lidarloc.max_iterations: 2147483647"},
      {run + " -m lidarloc --set lidarloc.threads=-1", "lidarloc.threads: -1"},
      {localize + " --set localize.max_range=3e6", "localize.max_range: 3000000"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path log = dir / ("case" + std::to_string(i));
    EXPECT_EQ(test::runCli(cases[i].first, log), 1) << cases[i].first;
    const std::string err = test::readText(log.string() + ".err");
    EXPECT_NE(err.find(cases[i].second), std::string::npos) << err;
    EXPECT_NE(err.find("is outside its range"), std::string::npos) << err;
  }
  EXPECT_FALSE(fs::exists(dir / "r"));
  EXPECT_FALSE(fs::exists(dir / "l"));
}

// What a method cannot do with a scan names the scan.
TEST(CliTrust, AMethodsErrorNamesTheScan) {
  const fs::path dir = test::scratchDir();
  test::writeScanFolder(dir / "drive", StreetScene(), 2, test::drivingMotion(0.5));
  const fs::path log = dir / "run";
  EXPECT_EQ(test::runCli("run " + (dir / "drive").string() +
                             " -m thesis-voxel-icp --set "
                             "thesis-voxel-icp.voxel_size=0.0001 --out " +
                             (dir / "r").string(),
                         log),
            1);
  const std::string err = test::readText(log.string() + ".err");
  EXPECT_NE(err.find("000000.ply"), std::string::npos) << err;
  EXPECT_NE(err.find("indices would overflow"), std::string::npos) << err;
}
