// lidarloc slam: loops found on a drive lap after lap around a block, each one right by
// the ground truth, a trajectory closer to the truth than the odometry's, and the CLI.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>

#include "pipeline/common/json_io.h"
#include "pipeline/localization/slam.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/runner.h"
#include "pipeline/simulation/simulation.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;

namespace {

const std::string kTinyTown = std::string(LIDARLOC_TEST_DATA_DIR) + "/towns/tiny.json";

// Two and a half laps around one block of the tiny town (about 220 m a lap).
const fs::path& loopDrive() {
  static const fs::path dir = [] {
    const fs::path d = test::scratchDir() / "loop";
    sim::SimulationConfig config;
    config.town = kTinyTown;
    config.seed = 4;
    config.frames = 650;
    config.loop_columns = config.loop_rows = 1;
    config.lidar = sim::lidarPreset("vlp16");
    config.format = PlyFormat::BinaryLittleEndian;
    sim::simulate(config, d, {"simulate", {}, false});
    return d;
  }();
  return dir;
}

MethodRun odometryOf(const Recording& recording) {
  RegistrationSetup setup = setUpRegistration({"lidarloc"}, {});
  PassOptions pass;
  pass.limits = setup.limits;
  return std::move(registerRecording(recording, setup.tasks, pass).front());
}

LocalizationParams localizeParams() {
  return LocalizationParams::fromParameters(
      ParameterDefaults::builtin().merged(kLocalizeSection, nlohmann::json::object()));
}

// Position RMSE after the rigid alignment that fits the estimate to the truth best
// (Umeyama's, through Eigen: not the evaluation library's).
double alignedPositionRmse(const std::vector<Pose>& poses, const Recording& recording) {
  Eigen::Matrix3Xd estimate(3, poses.size()), truth(3, poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    estimate.col(static_cast<Eigen::Index>(i)) = poses[i].translation();
    truth.col(static_cast<Eigen::Index>(i)) = recording.info(i).ground_truth->translation();
  }
  const Eigen::Matrix4d fit = Eigen::umeyama(estimate, truth, false);
  const Eigen::Matrix3Xd aligned = (fit.topLeftCorner<3, 3>() * estimate).colwise() + fit.topRightCorner<3, 1>();
  return std::sqrt((aligned - truth).colwise().squaredNorm().mean());
}

}  // namespace

TEST(Slam, ClosesTheLoopsOfADriveAroundABlockAndEachIsRight) {
  const Recording recording = Recording::open(loopDrive());
  const MethodRun odometry = odometryOf(recording);
  const SlamOptions options;
  const SlamResult slam = closeLoops(recording, odometry, localizeParams(), options);
  ASSERT_EQ(slam.poses.size(), odometry.poses.size());
  EXPECT_GE(slam.accepted, 10u) << slam.loops.size() << " candidates";
  for (const LoopCandidate& c : slam.loops) {
    EXPECT_GE(c.travel, options.min_loop_travel);
    if (!c.accepted) continue;
    // The measured pose of the query in the match's frame, against the ground truth's.
    const Pose truth =
        recording.info(c.match_frame).ground_truth->inverse() * *recording.info(c.query_frame).ground_truth;
    const Pose error = truth.inverse() * c.relative;
    EXPECT_LT(error.translation().norm(), 0.1) << "loop " << c.query_frame << " -> " << c.match_frame;
    EXPECT_LT(rotationAngle(error.linear()), 0.3 * M_PI / 180) << "loop " << c.query_frame << " -> " << c.match_frame;
  }
  const double before = alignedPositionRmse(odometry.poses, recording),
               after = alignedPositionRmse(slam.poses, recording);
  EXPECT_LT(after, 0.7 * before) << "odometry " << before << " m, slam " << after << " m";
  EXPECT_GT(slam.solver_iterations, 0);
  EXPECT_LT(slam.final_cost, slam.initial_cost);
}

TEST(Slam, WithoutRevisitsNoLoopIsAcceptedAndTheOdometryStands) {
  const Recording recording = Recording::open(loopDrive());
  MethodRun odometry = odometryOf(recording);
  // The first lap only: nothing is seen twice.
  odometry.poses.resize(250);
  odometry.frames.resize(250);
  const SlamResult slam = closeLoops(recording, odometry, localizeParams(), {});
  EXPECT_EQ(slam.accepted, 0u);
  for (std::size_t i = 0; i < slam.poses.size(); ++i)
    ASSERT_TRUE(slam.poses[i].isApprox(odometry.poses[i], 1e-12)) << "frame " << i;
}

TEST(SlamCli, WritesARunFolderWithItsLoops) {
  const fs::path out = test::scratchDir() / "results";
  ASSERT_EQ(test::runCli("--quiet slam " + loopDrive().string() + " --out " + out.string(), out.string() + "-log"), 0);
  const std::string loops = test::readText(out / "slam" / "loops.csv");
  EXPECT_EQ(loops.rfind("query_frame,match_frame,travel_m,", 0), 0u) << loops.substr(0, 200);
  EXPECT_NE(loops.find(",1,accepted,"), std::string::npos);
  const nlohmann::json run = readJsonFile(out / "slam" / "run.json");
  EXPECT_NE(run.dump().find("\"loops_accepted\""), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(out / "slam" / "poses_kitti.txt"));
  ASSERT_EQ(test::runCli(
                "--quiet eval " + out.string() + " --gt " + loopDrive().string() + " --out " + (out / "eval").string(),
                out.string() + "-eval"),
            0);
  EXPECT_NE(test::readText(out / "eval" / "metrics.md").find("slam"), std::string::npos);
}

