// lidarloc sweep: the plan reader (every key checked, lists expanded), the cells'
// identity, the summary tables, and the command on short simulated drives (run, resume,
// a failing cell alone, a second sweep refused, --collect).
#include <gtest/gtest.h>
#include <sys/file.h>

#include <cmath>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/sweep/cells.h"
#include "pipeline/sweep/plan.h"
#include "tests/test_support.h"

namespace lidarloc {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace sweep;

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

PlanVocabulary vocabulary() {
  PlanVocabulary v;
  v.methods = {"lidarloc", "pcl-gicp", "pcl-ndt"};
  static const std::set<std::string> kSimulate = {"town", "lidar", "frames", "seed", "traffic_seed", "sensor_tick"};
  v.simulate_option = [](const std::string& key) { return kSimulate.count(key) > 0; };
  v.check_parameters = [](const std::string& method, const json& parameters) {
    ParameterDefaults::builtin().merged(method, parameters);
  };
  return v;
}

// The plan of the issue, as written there.
constexpr const char* kIssuePlan = R"(recordings:
  - simulate: {town: suburb, lidar: vlp16, frames: 20, seed: [1, 2]}
  - path: ../shared/data/mulran-kaist03
methods:
  lidarloc: {voxel_size: [0.5, 1.0]}
  pcl-gicp: {}
eval: {align: se3}
)";

TEST(SweepPlan, ExpandsRecordingsAndParameterGrids) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml", kIssuePlan);
  const Plan plan = readPlan(dir / "plan.yaml", vocabulary());
  ASSERT_EQ(plan.recordings.size(), 3u);
  EXPECT_EQ(plan.recordings[0].simulate, json({{"town", "suburb"}, {"lidar", "vlp16"}, {"frames", 20}, {"seed", 1}}));
  EXPECT_EQ(plan.recordings[1].simulate["seed"], 2);
  EXPECT_EQ(plan.recordings[1].seed, "2");
  EXPECT_EQ(plan.recordings[0].label, "frames=20 lidar=vlp16 seed=1 town=suburb");
  EXPECT_EQ(plan.recordings[2].path, dir / "../shared/data/mulran-kaist03");  // relative to the plan
  EXPECT_TRUE(plan.recordings[2].simulate.is_null());
  ASSERT_EQ(plan.methods.size(), 3u);
  EXPECT_EQ(plan.methods[0].name, "lidarloc");
  EXPECT_EQ(plan.methods[0].parameters, json({{"voxel_size", 0.5}}));
  EXPECT_EQ(plan.methods[1].parameters, json({{"voxel_size", 1.0}}));
  EXPECT_EQ(plan.methods[2].name, "pcl-gicp");
  EXPECT_TRUE(plan.methods[2].parameters.empty());
  EXPECT_EQ(plan.eval.align, "se3");
  EXPECT_EQ(plan.parameter_names, std::vector<std::string>{"voxel_size"});
  EXPECT_EQ(cellsOf(plan).size(), 9u);

  // Two lists: their full product; listed combinations: each as given.
  writeText(dir / "grid.yaml",
            "recordings: [{path: a}]\n"
            "methods:\n"
            "  lidarloc: {voxel_size: [0.5, 1.0, 1.5], max_range: [50, 100]}\n"
            "  pcl-ndt: [{resolution: 1.0}, {resolution: 2.0, step_size: 0.2}]\n"
            "eval: {segments: [10, 20]}\n");
  const Plan grid = readPlan(dir / "grid.yaml", vocabulary());
  ASSERT_EQ(grid.methods.size(), 8u);
  EXPECT_EQ(grid.methods[5].parameters, json({{"max_range", 100}, {"voxel_size", 1.5}}));
  EXPECT_EQ(grid.methods[7].parameters, json({{"resolution", 2.0}, {"step_size", 0.2}}));
  EXPECT_EQ(grid.eval.segments, (std::vector<double>{10, 20}));
  EXPECT_EQ(grid.parameter_names, (std::vector<std::string>{"max_range", "resolution", "step_size", "voxel_size"}));
}

// Localization sets are cells of the simulated drives only, beside the methods.
TEST(SweepPlan, LocalizationSetsGoWithTheSimulatedDrives) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml",
            "recordings: [{path: a}, {simulate: {town: suburb, seed: [1, 2]}}]\n"
            "methods: {lidarloc: {}}\nlocalization: {init: [gt, global], map_voxel: 0.5}\n");
  const Plan plan = readPlan(dir / "plan.yaml", vocabulary());
  ASSERT_EQ(plan.methods.size(), 3u);
  EXPECT_EQ(plan.methods[1].name, kLocalizeMethod);
  EXPECT_EQ(plan.methods[2].parameters, json({{"init", "global"}, {"map_voxel", 0.5}}));
  EXPECT_EQ(plan.parameter_names, (std::vector<std::string>{"init", "map_voxel"}));
  const std::vector<Cell> cells = cellsOf(plan);
  ASSERT_EQ(cells.size(), 7u);  // the path: lidarloc alone; each drive: lidarloc and two localizations
  EXPECT_EQ(cells[0].recording, 0u);
  EXPECT_EQ(cells[1].recording, 1u);
}

// The README's example plan reads as it says: 3 recordings, 5 parameter sets.
TEST(SweepPlan, TheReadmeExampleReads) {
  const Plan plan = readPlan(fs::path(LIDARLOC_TEST_SOURCE_DIR) / "../assets/sweeps/example.yaml", vocabulary());
  EXPECT_EQ(plan.recordings.size(), 3u);
  EXPECT_EQ(plan.methods.size(), 5u);
  EXPECT_EQ(plan.recordings[2].path.filename(), "mulran-kaist03");
  EXPECT_EQ(cellsOf(plan).size(), 15u);
}

TEST(SweepPlan, NamesEveryWrongKeyAndValue) {
  const fs::path dir = test::scratchDir();
  const std::string methods = "methods: {lidarloc: {}}\n";
  const std::string recordings = "recordings: [{path: a}]\n";
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"recording: [{path: a}]\n" + methods,
       {"recording: unknown key", "known: recordings, methods, localization, eval"}},
      {methods, {"recordings: missing"}},
      {"recordings: [{path: a}]\n", {"methods: missing", "or localization"}},
      {"recordings: []\n" + methods, {"recordings: expected a list"}},
      {"recordings: [{path: a, simulate: {}}]\n" + methods, {"recordings[0]: expected {path"}},
      {"recordings: [{simulate: {colour: red}}]\n" + methods,
       {"recordings[0].simulate.colour", "not an option of lidarloc simulate"}},
      {"recordings: [{simulate: {out: x}}]\n" + methods, {"recordings[0].simulate.out"}},
      {"recordings: [{simulate: {seed: []}}]\n" + methods, {"recordings[0].simulate.seed", "an empty list"}},
      {"recordings: [{simulate: {seed: [[1]]}}]\n" + methods, {"recordings[0].simulate.seed", "a list of values"}},
      {recordings + "methods: {lidarlok: {}}\n", {"methods.lidarlok: unknown method", "lidarloc, pcl-gicp"}},
      {recordings + "methods: {lidarloc: {voxel: [1]}}\n", {"methods.lidarloc", "voxel"}},
      {recordings + "methods: {lidarloc: {voxel_size: [x]}}\n", {"methods.lidarloc", "voxel_size"}},
      {recordings + "methods: {lidarloc: {voxel_size: [1, -1]}}\n", {"methods.lidarloc", "voxel_size: -1 is outside"}},
      {recordings + "methods: {lidarloc: 3}\n", {"methods.lidarloc: expected"}},
      {recordings + "methods: {lidarloc: [{voxel_size: [1, 2]}]}\n", {"methods.lidarloc[0].voxel_size"}},
      {recordings + methods + "eval: {alignment: se3}\n", {"eval.alignment: unknown key", "known: align, segments"}},
      {recordings + methods + "localization: {init: gt}\n", {"localization: localizes simulated drives only"}},
      {"recordings: [{simulate: {}}]\nlocalization: {map_voxel: -1}\n", {"localization.map_voxel", "above 0"}},
      {"recordings: [{simulate: {}}]\nlocalization: {init: [1]}\n", {"localization.init", "gt, global"}},
      {"recordings: [{simulate: {}}]\nlocalization: {reach: 3}\n", {"localization", "reach"}},
      {recordings + methods + "eval: {align: affine}\n", {"eval.align", "none, origin, se3 or sim3"}},
      {recordings + methods + "eval: {segments: [10, -5]}\n", {"eval.segments", "above 0"}},
  };
  for (const auto& [text, fragments] : cases) {
    writeText(dir / "plan.yaml", text);
    const std::string message = test::errorOf([&] { readPlan(dir / "plan.yaml", vocabulary()); });
    EXPECT_NE(message.find("plan.yaml"), std::string::npos) << text << "\n" << message;
    for (const std::string& fragment : fragments)
      EXPECT_NE(message.find(fragment), std::string::npos) << text << "\n" << message;
  }
}

TEST(SweepCells, IdentityFollowsEveryInput) {
  const fs::path dir = test::scratchDir();
  fs::create_directories(dir / "rec" / "pointclouds");
  writeText(dir / "rec" / "pointclouds" / "000001.ply", "abc");
  writeText(dir / "plan.yaml",
            "recordings: [{path: rec}, {simulate: {seed: [1, 2]}}]\nmethods: {lidarloc: {voxel_size: [0.5, 1.0]}}\n");
  const Plan plan = readPlan(dir / "plan.yaml", vocabulary());
  const json path_identity = recordingIdentity(plan.recordings[0]);
  EXPECT_EQ(path_identity["files"][0]["name"], "pointclouds/000001.ply");
  EXPECT_EQ(path_identity["files"][0]["size"], 3);
  std::set<std::string> ids;
  for (const Cell& c : cellsOf(plan))
    ids.insert(hashOf(cellInputs(plan, c, recordingIdentity(plan.recordings[c.recording]))));
  EXPECT_EQ(ids.size(), 6u);  // every recording x parameter set its own
  for (const std::string& id : ids) EXPECT_EQ(id.size(), 16u);
  // The same inputs, the same cell; a file of the recording changed, another.
  const Cell first{0, 0};
  const std::string before = hashOf(cellInputs(plan, first, recordingIdentity(plan.recordings[0])));
  EXPECT_EQ(hashOf(cellInputs(plan, first, recordingIdentity(plan.recordings[0]))), before);
  writeText(dir / "rec" / "pointclouds" / "000001.ply", "abcd");
  EXPECT_NE(hashOf(cellInputs(plan, first, recordingIdentity(plan.recordings[0]))), before);
  Plan other = plan;
  other.eval.align = "se3";
  EXPECT_NE(hashOf(cellInputs(other, first, recordingIdentity(plan.recordings[0]))),
            hashOf(cellInputs(plan, first, recordingIdentity(plan.recordings[0]))));
  EXPECT_NE(test::errorOf([&] {
              recordingIdentity({dir / "missing", nullptr, "missing", ""});
            }).find("does not exist"),
            std::string::npos);
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

TEST(SweepTables, SummariseEachParameterSetOverItsRecordings) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml",
            "recordings: [{simulate: {seed: [1, 2]}}]\nmethods: {lidarloc: {voxel_size: [0.5, 1.0]}, pcl-gicp: {}}\n");
  const Plan plan = readPlan(dir / "plan.yaml", vocabulary());
  // ATE per (method set, seed); the second set's seed-2 cell failed, pcl-gicp's never ran.
  auto record = [](double ate, double hz) {
    CellRecord r;
    r.ok = true;
    r.metrics = {ate, ate / 10, std::nan(""), std::nan(""), hz, 1};
    r.seconds = 2;
    return r;
  };
  CellRecord failed;
  failed.error = "lidarloc parameter 'voxel_size', must be above 0";
  failed.seconds = 2;
  std::vector<SummaryRow> rows = {
      {&plan.recordings[0], &plan.methods[0], "c0", record(1.0, 50)},
      {&plan.recordings[0], &plan.methods[1], "c1", record(0.2, 80)},
      {&plan.recordings[0], &plan.methods[2], "c2", std::nullopt},
      {&plan.recordings[1], &plan.methods[0], "c3", record(3.0, 70)},
      {&plan.recordings[1], &plan.methods[1], "c4", failed},
      {&plan.recordings[1], &plan.methods[2], "c5", std::nullopt},
  };
  writeSummaryTables(dir, plan, rows);
  const std::vector<std::string> cells = lines(test::readText(dir / "cells.csv"));
  ASSERT_EQ(cells.size(), 7u);
  EXPECT_EQ(cells[0],
            "cell,recording,seed,method,voxel_size,status,error,ate_rmse_m,rpe_rmse_m,drift_t_percent,"
            "drift_r_deg_per_100m,hz,flagged_frames,seconds");
  EXPECT_EQ(cells[1], "c0,seed=1,1,lidarloc,0.5,ok,,1,0.1,,,50,1,2");
  EXPECT_EQ(cells[3], "c2,seed=1,1,pcl-gicp,,pending,,,,,,,,");
  EXPECT_EQ(cells[5], "c4,seed=2,2,lidarloc,1.0,failed,\"lidarloc parameter 'voxel_size', must be above 0\",,,,,,,2");

  const std::vector<std::string> table = lines(test::readText(dir / "table.csv"));
  ASSERT_EQ(table.size(), 4u);
  // voxel 0.5: ATE 1 and 3 (mean 2, sample std sqrt 2, median 2, worst 3); Hz 50 and 70 (worst 50).
  EXPECT_EQ(table[1].substr(0, table[1].find(",rpe")),
            "lidarloc,voxel_size=0.5,2,2,2,1.41421,2,3,0.2,0.141421,0.2,0.3,,,,,,,,,60,14.1421,60,50");
  EXPECT_EQ(table[2].substr(0, 30), "lidarloc,voxel_size=1.0,2,1,0.");
  EXPECT_EQ(table[3].substr(0, 18), "pcl-gicp,defaults,");
  const std::string md = test::readText(dir / "table.md");
  // The best mean ATE and Hz are the second set's, in bold; the first set's are not.
  EXPECT_NE(md.find("**0.2 ± 0 (median 0.2, worst 0.2)**"), std::string::npos) << md;
  EXPECT_NE(md.find("**80 ± 0 (median 80, worst 80)**"), std::string::npos) << md;
  EXPECT_NE(md.find(" 2 ± 1.41421 (median 2, worst 3) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 1/2 |"), std::string::npos) << md;
  const std::string tex = test::readText(dir / "table.tex");
  EXPECT_NE(tex.find("\\toprule"), std::string::npos);
  EXPECT_NE(tex.find("\\textbf{$0.2 \\pm 0$}"), std::string::npos) << tex;
  EXPECT_NE(tex.find("voxel\\_size=0.5"), std::string::npos) << tex;
}

// ------------------------------------------------------------------ the command
std::map<std::string, std::string> rowByCell(const fs::path& cells_csv, std::size_t column) {
  std::map<std::string, std::string> rows;
  const std::vector<std::string> all = lines(test::readText(cells_csv));
  for (std::size_t i = 1; i < all.size(); ++i) {
    std::vector<std::string> fields;
    std::stringstream ss(all[i]);
    for (std::string f; std::getline(ss, f, ',');) fields.push_back(f);
    if (fields.size() > column) rows[fields[0]] = fields[column];
  }
  return rows;
}

TEST(SweepCli, RunsEveryCellResumesAndKeepsAFailingCellAlone) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml",
            "recordings:\n  - simulate: {town: suburb, lidar: vlp16, frames: 4, seed: [1, 2]}\n"
            "methods:\n  lidarloc: {max_range: [100, 1]}\neval: {align: se3}\n");
  const fs::path out = dir / "sweep";
  ASSERT_EQ(
      test::runCli("sweep " + (dir / "plan.yaml").string() + " --out " + out.string() + " --jobs 2", dir / "first"), 0)
      << test::readText(dir / "first.err");
  const std::map<std::string, std::string> status = rowByCell(out / "summary" / "cells.csv", 5);
  ASSERT_EQ(status.size(), 4u);
  std::size_t ok = 0;
  for (const auto& [cell, s] : status) ok += s == "ok";
  EXPECT_EQ(ok, 2u);
  const std::string cells_csv = test::readText(out / "summary" / "cells.csv");
  EXPECT_NE(cells_csv.find("max_range"), std::string::npos);
  EXPECT_NE(test::readText(dir / "first.err").find("failed: "), std::string::npos);
  EXPECT_EQ(std::distance(fs::directory_iterator(out / "recordings"), fs::directory_iterator{}), 2);  // made once
  for (const auto& [cell, s] : status) {
    const json record = readJsonFile(out / "cells" / cell / "cell.json");
    if (s == "ok") {
      EXPECT_GT(record["metrics"]["hz"].get<double>(), 0) << cell;
      EXPECT_TRUE(fs::exists(out / "cells" / cell / "eval" / "metrics.json"));
    } else {
      EXPECT_NE(record["error"].get<std::string>().find("range limits"), std::string::npos) << record.dump();
    }
  }

  // The summary's page links every cell's own files, and shows the figures.
  const std::string index = test::readText(out / "summary" / "index.html");
  for (const auto& [cell, s] : status) {
    EXPECT_NE(index.find("../cells/" + cell + "/cell.json"), std::string::npos) << cell;
    EXPECT_EQ(index.find("../cells/" + cell + "/eval/metrics.md") != std::string::npos, s == "ok") << cell;
  }
  for (const char* figure : {"box_plots.png", "sensitivity_max_range.png", "worst_path.png"}) {
    EXPECT_TRUE(fs::exists(out / "summary" / "figures" / figure)) << figure;
    EXPECT_NE(index.find(std::string("figures/") + figure), std::string::npos) << figure;
  }

  // Again: the finished cells are kept as they are, the failed ones run again.
  std::map<std::string, fs::file_time_type> written;
  for (const auto& [cell, s] : status) written[cell] = fs::last_write_time(out / "cells" / cell / "cell.json");
  ASSERT_EQ(test::runCli("sweep " + (dir / "plan.yaml").string() + " --out " + out.string(), dir / "second"), 0)
      << test::readText(dir / "second.err");
  EXPECT_NE(test::readText(dir / "second.err").find("4 cells, 2 done before, 2 to run"), std::string::npos)
      << test::readText(dir / "second.err");
  for (const auto& [cell, s] : status)
    if (s == "ok") {
      EXPECT_EQ(fs::last_write_time(out / "cells" / cell / "cell.json"), written[cell]) << cell;
    }

  const std::string resumed_csv = test::readText(out / "summary" / "cells.csv");

  // A second sweep in the same folder at the same time is refused.
  const int lock = ::open((out / ".lidarloc-sweep.lock").c_str(), O_RDWR);
  ASSERT_GE(lock, 0);
  ASSERT_EQ(::flock(lock, LOCK_EX | LOCK_NB), 0);
  EXPECT_EQ(test::runCli("sweep " + (dir / "plan.yaml").string() + " --out " + out.string(), dir / "locked"), 1);
  EXPECT_NE(test::readText(dir / "locked.err").find("another lidarloc sweep is running"), std::string::npos);
  ::close(lock);

  // The summary on its own, from the folder.
  fs::remove_all(out / "summary");
  ASSERT_EQ(test::runCli("sweep --collect " + out.string(), dir / "collect"), 0) << test::readText(dir / "collect.err");
  EXPECT_EQ(test::readText(out / "summary" / "cells.csv"), resumed_csv);
  EXPECT_NE(test::readText(out / "summary" / "table.md").find("max_range=1 "), std::string::npos);
}

// Localization cells: one survey map of the town for both drives, localize from the
// ground-truth start, evaluated in the map's frame.
TEST(SweepCli, LocalizesEachDriveInOneMapOfItsTown) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml",
            "recordings:\n  - simulate: {town: suburb, lidar: vlp16, frames: 6, seed: [1, 2]}\n"
            "localization: {init: gt}\n");
  const fs::path out = dir / "sweep";
  ASSERT_EQ(test::runCli("sweep " + (dir / "plan.yaml").string() + " --out " + out.string(), dir / "sweep"), 0)
      << test::readText(dir / "sweep.err");
  EXPECT_EQ(std::distance(fs::directory_iterator(out / "maps"), fs::directory_iterator{}), 1);
  const std::map<std::string, std::string> status = rowByCell(out / "summary" / "cells.csv", 5);
  const std::map<std::string, std::string> ate = rowByCell(out / "summary" / "cells.csv", 7);
  ASSERT_EQ(status.size(), 2u);
  for (const auto& [cell, s] : status) {
    EXPECT_EQ(s, "ok") << cell;
    EXPECT_LT(std::stod(ate.at(cell)), 0.2) << cell;
    EXPECT_TRUE(fs::exists(out / "cells" / cell / "results" / "localize"));
    EXPECT_NE(test::readText(out / "cells" / cell / "log.txt").find("ATE RMSE (none)"), std::string::npos);
  }
}

// The metrics of every cell (ATE and RPE, bit for bit as printed), by cell.
std::map<std::string, std::string> accuracyByCell(const fs::path& cells_csv) {
  std::map<std::string, std::string> ate = rowByCell(cells_csv, 7), rpe = rowByCell(cells_csv, 8);
  for (auto& [cell, value] : ate) value += " " + rpe[cell];
  return ate;
}

// A sweep killed mid-way (SIGKILL to it and its commands) leaves no cell that looks
// finished; the next one runs what is missing, and the summary equals that of a sweep
// that was never interrupted.
TEST(SweepCli, AKilledSweepResumesToTheSameSummary) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml",
            "recordings:\n  - simulate: {town: suburb, lidar: vlp16, frames: 6, seed: [3, 4]}\n"
            "methods:\n  lidarloc: {voxel_size: [0.8, 1.2]}\n");
  const std::string plan = (dir / "plan.yaml").string();
  ASSERT_EQ(test::runCli("sweep " + plan + " --out " + (dir / "whole").string(), dir / "whole"), 0)
      << test::readText(dir / "whole.err");

  const fs::path killed = dir / "killed";
  // In a session of its own, so that one signal reaches the sweep and every command it runs.
  const std::string start = "setsid " + std::string(LIDARLOC_CLI) + " sweep " + plan + " --jobs 1 --out " +
                            killed.string() + " >" + (dir / "killed.log").string() + " 2>&1 & echo $! >" +
                            (dir / "killed.pid").string();
  ASSERT_EQ(std::system(start.c_str()), 0);
  auto cellsStaged = [&] {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(killed / "cells", ec))
      if (entry.path().filename().string().find(".partial-") != std::string::npos) return true;
    return false;
  };
  for (int i = 0; i < 600 && !cellsStaged(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(cellsStaged()) << test::readText(dir / "killed.log");
  const pid_t pid = std::stoi(test::readText(dir / "killed.pid"));
  ::kill(-pid, SIGKILL);
  for (int i = 0; i < 200 && ::kill(-pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::size_t finished = 0;
  for (const auto& entry : fs::directory_iterator(killed / "cells")) {
    const bool staged = entry.path().filename().string().find(".partial-") != std::string::npos;
    EXPECT_EQ(fs::exists(entry.path() / "cell.json"), !staged) << entry.path();
    finished += !staged;
  }
  EXPECT_LT(finished, 4u);

  ASSERT_EQ(test::runCli("sweep " + plan + " --out " + killed.string(), dir / "resumed"), 0)
      << test::readText(dir / "resumed.err");
  EXPECT_NE(test::readText(dir / "resumed.err").find(std::to_string(finished) + " done before"), std::string::npos)
      << test::readText(dir / "resumed.err");
  for (const auto& entry : fs::directory_iterator(killed / "cells"))
    EXPECT_EQ(entry.path().filename().string().find(".partial-"), std::string::npos) << entry.path();
  const auto whole = accuracyByCell(dir / "whole" / "summary" / "cells.csv");
  EXPECT_EQ(whole.size(), 4u);
  EXPECT_EQ(accuracyByCell(killed / "summary" / "cells.csv"), whole);
}

TEST(SweepCli, RefusesAWrongPlanAndAFolderItDidNotMake) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "plan.yaml", "recordings: [{simulate: {frames: 2, colour: red}}]\nmethods: {lidarloc: {}}\n");
  EXPECT_EQ(test::runCli("sweep " + (dir / "plan.yaml").string() + " --out " + (dir / "sweep").string(), dir / "bad"),
            1);
  EXPECT_NE(test::readText(dir / "bad.err").find("recordings[0].simulate.colour"), std::string::npos)
      << test::readText(dir / "bad.err");
  EXPECT_FALSE(fs::exists(dir / "sweep"));

  // A folder of someone else's that holds a name the sweep writes is left as it is.
  writeText(dir / "plan.yaml", "recordings: [{simulate: {frames: 2}}]\nmethods: {lidarloc: {}}\n");
  fs::create_directories(dir / "mine");
  writeText(dir / "mine" / "plan.json", "my own notes");
  EXPECT_EQ(test::runCli("sweep " + (dir / "plan.yaml").string() + " --out " + (dir / "mine").string(), dir / "mine"),
            1);
  EXPECT_NE(test::readText(dir / "mine.err").find("it holds plan.json, which no lidarloc sweep wrote"),
            std::string::npos)
      << test::readText(dir / "mine.err");
  EXPECT_EQ(test::readText(dir / "mine" / "plan.json"), "my own notes");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "mine"), fs::directory_iterator{}), 1);
}

}  // namespace
}  // namespace lidarloc
