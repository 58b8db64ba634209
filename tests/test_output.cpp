// Output ownership: what an --out may replace, what it refuses, and that replacing
// is atomic both ways (pipeline/common/atomic_output.h).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "tests/test_support.h"

namespace lidarloc {
namespace {
namespace fs = std::filesystem;

void writeText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// Writes one output holding `file` with `text`, as a command would.
void writeOutput(const fs::path& target, const std::string& file, const std::string& text,
                 const OutputPolicy& policy = {"test"}) {
  AtomicDirectory out(target, policy);
  writeText(out.path() / file, text);
  out.commit();
}

std::vector<std::string> entriesOf(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

// The message of the Error that fn throws, or "" when it throws none.
template <typename Fn>
std::string refusal(Fn&& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

TEST(Output, NewOutputCarriesAMarkerListingWhatItWrote) {
  const fs::path dir = test::scratchDir();
  writeOutput(dir / "out", "sub/a.txt", "A");
  EXPECT_EQ(test::readText(dir / "out/sub/a.txt"), "A");
  const auto marker = nlohmann::json::parse(test::readText(dir / "out" / kOutputMarker));
  EXPECT_EQ(marker["command"], "test");
  EXPECT_EQ(marker["entries"], (nlohmann::json{"sub/", "sub/a.txt"}));
  EXPECT_FALSE(marker["lidarloc_version"].get<std::string>().empty());
  EXPECT_EQ(entriesOf(dir), std::vector<std::string>{"out"}) << "no staging or replaced folder is left";
}

TEST(Output, ReplacesWhatLidarlocWroteAndEmptyFolders) {
  const fs::path dir = test::scratchDir();
  writeOutput(dir / "out", "a.txt", "old");
  writeOutput(dir / "out", "b.txt", "new");
  EXPECT_EQ(entriesOf(dir / "out"), (std::vector<std::string>{kOutputMarker, "b.txt"}));
  fs::create_directories(dir / "empty");
  writeOutput(dir / "empty", "b.txt", "new");
  EXPECT_EQ(test::readText(dir / "empty/b.txt"), "new");
  EXPECT_EQ(entriesOf(dir), (std::vector<std::string>{"empty", "out"}));
}

TEST(Output, RefusesFoldersItDidNotWriteUnlessForced) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "thesis/chapter1.tex", "years of work");
  const std::string message = refusal([&] { writeOutput(dir / "thesis", "a.txt", "x"); });
  EXPECT_NE(message.find("refusing to replace " + (dir / "thesis").string()), std::string::npos) << message;
  EXPECT_NE(message.find("chapter1.tex"), std::string::npos) << message;
  EXPECT_NE(message.find("--force"), std::string::npos) << message;
  EXPECT_EQ(test::readText(dir / "thesis/chapter1.tex"), "years of work");
  EXPECT_EQ(entriesOf(dir), std::vector<std::string>{"thesis"}) << "nothing staged";

  writeOutput(dir / "thesis", "a.txt", "x", {"test", {}, true});
  EXPECT_EQ(entriesOf(dir / "thesis"), (std::vector<std::string>{kOutputMarker, "a.txt"}));
}

TEST(Output, UserFilesInsideAnOutputAreNotReplaced) {
  const fs::path dir = test::scratchDir();
  writeOutput(dir / "out", "metrics.csv", "lidarloc's");
  writeText(dir / "out/my notes.txt", "mine");
  writeText(dir / "out/figures/mine.png", "mine");
  const std::string message = refusal([&] { writeOutput(dir / "out", "metrics.csv", "again"); });
  EXPECT_NE(message.find("did not write"), std::string::npos) << message;
  EXPECT_NE(message.find("my notes.txt"), std::string::npos) << message;
  EXPECT_NE(message.find("figures/"), std::string::npos) << message;
  EXPECT_EQ(test::readText(dir / "out/my notes.txt"), "mine");
  EXPECT_EQ(test::readText(dir / "out/metrics.csv"), "lidarloc's");
}

TEST(Output, OutputsInsideOutputsAreJudgedByTheirOwnMarker) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "demo/notes.txt", "mine");
  writeOutput(dir / "demo/report", "index.html", "report");
  writeOutput(dir / "all", "x.txt", "x");
  fs::rename(dir / "demo/report", dir / "all/report");  // an output nested in another
  writeOutput(dir / "all", "y.txt", "y");               // replaces both: lidarloc wrote all of it
  EXPECT_EQ(entriesOf(dir / "all"), (std::vector<std::string>{kOutputMarker, "y.txt"}));
  writeText(dir / "all/report/mine.txt", "mine");
  fs::create_directories(dir / "all/report");
  writeOutput(dir / "all/report", "index.html", "r", {"test", {}, true});
  writeText(dir / "all/report/extra.txt", "mine");
  EXPECT_NE(refusal([&] { writeOutput(dir / "all", "z.txt", "z"); }).find("report/extra.txt"), std::string::npos);
}

TEST(Output, RefusesFilesAndLinks) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "notes.txt", "mine");
  EXPECT_NE(refusal([&] {
              writeOutput(dir / "notes.txt", "a", "x", {"test", {}, true});
            }).find("file"),
            std::string::npos);
  EXPECT_EQ(test::readText(dir / "notes.txt"), "mine");
  fs::create_directories(dir / "real");
  writeText(dir / "real/data.txt", "mine");
  fs::create_directory_symlink(dir / "real", dir / "link");
  EXPECT_NE(refusal([&] {
              writeOutput(dir / "link", "a", "x", {"test", {}, true});
            }).find("symbolic link"),
            std::string::npos);
  EXPECT_EQ(test::readText(dir / "real/data.txt"), "mine");
}

TEST(Output, ProtectedPathsAreRefusedEvenWithForce) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "work/recording/scan.pcd", "scan");
  writeText(dir / "work/results/lidarloc/poses_kitti.txt", "poses");
  const fs::path cwd = fs::current_path();
  fs::current_path(dir / "work");
  const std::string home = std::getenv("HOME") ? std::getenv("HOME") : "";
  const OutputPolicy policy{"test", {"recording", "results/lidarloc/poses_kitti.txt"}, true};
  struct Case {
    fs::path target;
    std::string reason;
  };
  std::vector<Case> cases = {{".", "working folder"},
                             {"..", "contains the working folder"},
                             {"./", "working folder"},
                             {"/", "root folder"},
                             {"recording", "input of this command"},
                             {"recording/../recording/", "input of this command"},
                             {"results", "contains results/lidarloc/poses_kitti.txt"},
                             {"results/lidarloc", "contains results/lidarloc/poses_kitti.txt"}};
  if (!home.empty()) cases.push_back({home, "home folder"});
  for (const Case& c : cases) {
    const std::string message = refusal([&] { checkOutputTarget(c.target, policy); });
    EXPECT_NE(message.find(c.reason), std::string::npos) << c.target << ": " << message;
  }
  // Inside an input: a new folder is fine, an existing one lidarloc did not write is
  // not replaced, --force or not.
  EXPECT_EQ(refusal([&] { checkOutputTarget("recording/figures", policy); }), "");
  fs::create_directories("recording/figures");
  writeText("recording/figures/mine.png", "mine");
  EXPECT_NE(refusal([&] { checkOutputTarget("recording/figures", policy); }).find("--force does not apply"),
            std::string::npos);
  fs::current_path(cwd);
  EXPECT_EQ(test::readText(dir / "work/recording/scan.pcd"), "scan");
  EXPECT_EQ(test::readText(dir / "work/results/lidarloc/poses_kitti.txt"), "poses");
}

TEST(Output, AFailedCommitPutsEveryOldOutputBack) {
  const fs::path dir = test::scratchDir();
  writeOutput(dir / "a", "a.txt", "old a");
  // b is staged inside a's old output: when a's old output moves aside, b's staging
  // goes with it, so moving b into place fails after a's new output was moved in.
  AtomicDirectory a(dir / "a", {"test", {}, true}), b(dir / "a/b", {"test"});
  writeText(a.path() / "a.txt", "new a");
  writeText(b.path() / "b.txt", "new b");
  EXPECT_NE(refusal([&] { AtomicDirectory::commitAll({&a, &b}); }).find("cannot move"), std::string::npos);
  EXPECT_EQ(test::readText(dir / "a/a.txt"), "old a");
  EXPECT_FALSE(fs::exists(dir / "a/b"));
  EXPECT_TRUE(fs::exists(a.path() / "a.txt")) << "the new output is back in staging, removed by its destructor";
  for (const std::string& name : entriesOf(dir)) EXPECT_EQ(name.find(".replaced-"), std::string::npos) << name;
}

TEST(Output, ContainersAreRemovedUnlessSomethingWasWrittenIntoThem) {
  const fs::path dir = test::scratchDir();
  { OutputContainer results(dir / "results", {"run"}); }
  EXPECT_FALSE(fs::exists(dir / "results"));
  {
    OutputContainer results(dir / "results", {"run"});
    writeOutput(dir / "results/lidarloc", "poses.txt", "p");
  }
  EXPECT_EQ(entriesOf(dir / "results"), (std::vector<std::string>{kOutputMarker, "lidarloc"}));
  writeText(dir / "mine/notes.txt", "mine");
  { OutputContainer results(dir / "mine", {"run"}); }  // a user's folder is used as it is
  EXPECT_EQ(entriesOf(dir / "mine"), std::vector<std::string>{"notes.txt"});
  writeText(dir / "file", "mine");
  EXPECT_NE(refusal([&] { OutputContainer results(dir / "file", {"run"}); }), "");
}

}  // namespace
}  // namespace lidarloc
