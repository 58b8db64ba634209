// lidarloc sweep --engine slurm on a real single-node Slurm cluster (tests/slurm/cluster.sh:
// Debian's slurm-wlm and munge, ports on localhost, MaxArraySize 4 so that the cells are
// chunked): its cells equal the local engine's, a task cancelled mid-run leaves its cells
// failed and the resume gives the same summary, a bad parameter fails alone, and a second
// sweep is refused while the jobs run. Skips where the cluster cannot start, unless
// LIDARLOC_REQUIRE_SLURM is set (CI).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <utility>

#include "pipeline/common/json_io.h"
#include "tests/test_support.h"

namespace lidarloc {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// The cluster's MaxArraySize: 8 cells go in 4 tasks of 2.
constexpr int kMaxArraySize = 4;

class SlurmCluster : public ::testing::Environment {
 public:
  static std::string& unavailable() {
    static std::string reason;
    return reason;
  }

  void SetUp() override {
    dir_ = fs::path(LIDARLOC_TEST_BINARY_DIR) / "scratch" / "slurm-cluster";
    script_ = std::string(LIDARLOC_TEST_SOURCE_DIR) + "/slurm/cluster.sh";
    std::system(("bash " + script_ + " stop " + dir_.string() + " 2>/dev/null").c_str());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string start = "bash " + script_ + " start " + (dir_ / "cluster").string() + " " +
                              std::to_string(kMaxArraySize) + " >" + (dir_ / "conf").string() + " 2>" +
                              (dir_ / "start.err").string();
    if (std::system(start.c_str()) != 0) {
      unavailable() = "the test Slurm cluster did not start: " + test::readText(dir_ / "start.err");
      return;
    }
    std::string conf = test::readText(dir_ / "conf");
    while (!conf.empty() && conf.back() == '\n') conf.pop_back();
    ::setenv("SLURM_CONF", conf.c_str(), 1);
    started_ = true;
  }

  void TearDown() override {
    if (started_) std::system(("bash " + script_ + " stop " + (dir_ / "cluster").string()).c_str());
  }

 private:
  fs::path dir_;
  std::string script_;
  bool started_ = false;
};

const auto* const kCluster = ::testing::AddGlobalTestEnvironment(new SlurmCluster);

#define REQUIRE_SLURM_CLUSTER()                      \
  do {                                               \
    if (!SlurmCluster::unavailable().empty()) {      \
      if (std::getenv("LIDARLOC_REQUIRE_SLURM"))     \
        FAIL() << SlurmCluster::unavailable();       \
      else                                           \
        GTEST_SKIP() << SlurmCluster::unavailable(); \
    }                                                \
  } while (0)

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

std::vector<std::vector<std::string>> csvRows(const fs::path& file) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(test::readText(file));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields;
    std::string field;
    bool quoted = false;
    for (char c : line) {
      if (c == '"')
        quoted = !quoted;
      else if (c == ',' && !quoted)
        fields.push_back(std::exchange(field, {}));
      else
        field += c;
    }
    fields.push_back(field);
    rows.push_back(fields);
  }
  return rows;
}

// cells.csv of the sweep in `folder` by cell, every column but the measured times (hz,
// seconds): the status, the error (the folder's name in it as DIR) and every metric as
// printed.
std::map<std::string, std::string> cellsWithoutTimes(const fs::path& folder) {
  const fs::path cells_csv = folder / "summary" / "cells.csv";
  const auto rows = csvRows(cells_csv);
  std::map<std::string, std::string> cells;
  if (rows.empty()) return cells;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    std::string text;
    for (std::size_t k = 0; k < rows[i].size() && k < rows[0].size(); ++k)
      if (rows[0][k] != "hz" && rows[0][k] != "seconds") {
        std::string value = rows[i][k];
        for (std::size_t at; (at = value.find(folder.string())) != std::string::npos;)
          value.replace(at, folder.string().size(), "DIR");
        text += rows[0][k] + "=" + value + " ";
      }
    cells[rows[i][0]] = text;
  }
  return cells;
}

// Waits until squeue knows none of these jobs as queued or running.
bool jobsEnd(const json& jobs, std::chrono::seconds limit) {
  std::string ids;
  for (const auto& [kind, id] : jobs.items()) ids += (ids.empty() ? "" : ",") + id.get<std::string>();
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    std::FILE* squeue = ::popen(("squeue --noheader --jobs=" + ids + " 2>/dev/null").c_str(), "r");
    char buffer[256];
    const bool listed = squeue && std::fgets(buffer, sizeof buffer, squeue) != nullptr;
    if (squeue) ::pclose(squeue);
    if (!listed) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

TEST(SlurmSweep, CellsEqualTheLocalEnginesInChunkedTasks) {
  REQUIRE_SLURM_CLUSTER();
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml",
            "recordings:\n  - simulate: {town: suburb, lidar: vlp16, frames: 4, seed: [1, 2]}\n"
            "methods:\n  lidarloc: {voxel_size: [0.8, 1.2]}\n  pcl-icp: {max_correspondence_distance: [0.5, 1.0]}\n"
            "eval: {align: se3}\n");
  const std::string plan = (dir / "plan.yaml").string();
  ASSERT_EQ(test::runCli("sweep " + plan + " --out " + (dir / "local").string(), dir / "local"), 0)
      << test::readText(dir / "local.err");
  ASSERT_EQ(test::runCli("sweep " + plan + " --out " + (dir / "slurm").string() +
                             " --engine slurm --slurm-option=--time=00:10:00",
                         dir / "slurm"),
            0)
      << test::readText(dir / "slurm.err");
  EXPECT_NE(test::readText(dir / "slurm.err").find("submitted 8 cells in 4 tasks"), std::string::npos)
      << test::readText(dir / "slurm.err");
  const auto local = cellsWithoutTimes(dir / "local");
  ASSERT_EQ(local.size(), 8u);
  for (const auto& [cell, row] : local) EXPECT_NE(row.find("status=ok"), std::string::npos) << row;
  EXPECT_EQ(cellsWithoutTimes(dir / "slurm"), local);
  EXPECT_EQ(test::readText(dir / "slurm" / "summary" / "table.md").substr(0, 200),
            test::readText(dir / "local" / "summary" / "table.md").substr(0, 200));
  EXPECT_TRUE(fs::exists(dir / "slurm" / "summary" / "figures" / "box_plots.png"));
  EXPECT_NE(test::readText(dir / "slurm" / "summary" / "index.html").find("figures/sensitivity_voxel_size.png"),
            std::string::npos);
  // Each drive made once, by the drives' array; the summary by its own job as well.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "slurm" / "recordings"), fs::directory_iterator{}), 2);
  const json jobs = readJsonFile(dir / "slurm" / "slurm" / "jobs.json");
  EXPECT_TRUE(
      fs::exists(dir / "slurm" / "slurm" / "logs" / ("collect-" + jobs["collect"].get<std::string>() + ".log")));
  for (int task = 0; task < kMaxArraySize; ++task)
    EXPECT_NE(test::readText(dir / "slurm" / "slurm" / "logs" /
                             ("cells-" + jobs["cells"].get<std::string>() + "_" + std::to_string(task) + ".log"))
                  .find(" ok"),
              std::string::npos)
        << task;
}

TEST(SlurmSweep, ACancelledTaskLeavesItsCellsFailedAndTheResumeGivesTheSameSummary) {
  REQUIRE_SLURM_CLUSTER();
  const fs::path dir = test::scratchDir();
  // The second parameter value is out of its range: those cells fail alone, with the message.
  writeText(dir / "plan.yaml",
            "recordings:\n  - simulate: {town: suburb, lidar: vlp16, frames: 40, seed: [5, 6]}\n"
            "methods:\n  lidarloc: {max_range: [100, 1]}\neval: {align: se3}\n");
  const std::string plan = (dir / "plan.yaml").string();
  ASSERT_EQ(test::runCli("sweep " + plan + " --out " + (dir / "local").string(), dir / "local"), 0)
      << test::readText(dir / "local.err");

  const fs::path out = dir / "slurm";
  ASSERT_EQ(
      test::runCli("sweep " + plan + " --out " + out.string() + " --engine slurm --jobs 1 --no-wait", dir / "submit"),
      0)
      << test::readText(dir / "submit.err");
  const json jobs = readJsonFile(out / "slurm" / "jobs.json");
  // While the jobs run, no other sweep writes into the folder.
  EXPECT_EQ(test::runCli("sweep " + plan + " --out " + out.string(), dir / "second"), 1);
  EXPECT_NE(test::readText(dir / "second.err").find("still queued or running"), std::string::npos)
      << test::readText(dir / "second.err");

  // Cancel the cells' array while its first cell runs.
  auto cellStaged = [&] {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(out / "cells", ec))
      if (entry.path().filename().string().find(".partial-") != std::string::npos) return true;
    return false;
  };
  for (int i = 0; i < 1200 && !cellStaged(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(25));
  ASSERT_TRUE(cellStaged());
  ASSERT_EQ(std::system(("scancel " + jobs["cells"].get<std::string>()).c_str()), 0);
  ASSERT_TRUE(jobsEnd(jobs, std::chrono::seconds(120)));

  const auto cancelled = csvRows(out / "summary" / "cells.csv");
  ASSERT_EQ(cancelled.size(), 5u);
  std::size_t recorded_cancelled = 0;
  for (std::size_t i = 1; i < cancelled.size(); ++i) {
    EXPECT_TRUE(fs::exists(out / "cells" / cancelled[i][0] / "cell.json")) << cancelled[i][0];
    recorded_cancelled += cancelled[i][6].find("ended before the cell finished (CANCELLED") != std::string::npos;
  }
  EXPECT_GE(recorded_cancelled, 3u) << test::readText(out / "summary" / "cells.csv");
  for (const auto& entry : fs::directory_iterator(out / "cells"))
    EXPECT_EQ(entry.path().filename().string().find(".partial-"), std::string::npos) << entry.path();

  // The resume runs what the cancel left; its summary equals the local engine's.
  ASSERT_EQ(test::runCli("sweep " + plan + " --out " + out.string() + " --engine slurm", dir / "resume"), 0)
      << test::readText(dir / "resume.err");
  const auto local = cellsWithoutTimes(dir / "local");
  ASSERT_EQ(local.size(), 4u);
  EXPECT_EQ(cellsWithoutTimes(out), local);
  std::size_t range_errors = 0;
  for (const auto& [cell, row] : local) range_errors += row.find("range limits") != std::string::npos;
  EXPECT_EQ(range_errors, 2u);
}

}  // namespace
}  // namespace lidarloc
