// The runner: fallback on implausible frames, result files that parse back and match,
// the native (CARLA) frame of pair files, and parameter overrides.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "pipeline/common/error.h"
#include "pipeline/geometry/carla.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/thesis_pairs.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/runner.h"
#include "pipeline/registration/registry.h"
#include "tests/registration_scene.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;
using test::StreetScene;

namespace {

RegistrationSetup setUp(const std::string& methods, const std::vector<std::string>& assignments = {}) {
  ParameterOverrides overrides;
  for (const std::string& a : assignments) overrides.addAssignment(a);
  return setUpRegistration(parseMethodList(methods), overrides);
}

std::vector<std::string> lines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> result;
  for (std::string line; std::getline(in, line);) result.push_back(line);
  return result;
}

TEST(Runner, CorruptedFrameFallsBackToThePrediction) {
  const fs::path dir = test::scratchDir() / "drive";
  const Pose motion = test::drivingMotion(0.5);
  const std::vector<Pose> truth =
      test::writeScanFolder(dir, StreetScene(), 7, motion, {{3, StreetScene::noise(20000, 5)}});
  const Recording recording = Recording::open(dir);
  RegistrationSetup setup = setUp("pcl-gicp");
  const std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, {setup.limits, 0});
  ASSERT_EQ(runs.size(), 1u);
  const MethodRun& run = runs[0];
  ASSERT_EQ(run.frames.size(), 7u);
  EXPECT_TRUE(run.frames[3].flagged);
  EXPECT_FALSE(run.frames[3].reason.empty());
  // The prediction is the previous frame's motion.
  EXPECT_TRUE(run.frames[3].motion.isApprox(run.frames[2].motion));
  for (std::size_t i : {1, 2, 5, 6})
    EXPECT_FALSE(run.frames[i].flagged) << "frame " << i << " " << run.frames[i].reason;
  // The motion is constant, so the prediction is right where registration failed.
  EXPECT_TRUE(run.poses.front().isApprox(truth.front()));
  for (std::size_t i = 1; i < run.frames.size(); ++i)
    EXPECT_LT(test::translationError(run.frames[i].motion, motion), 0.05) << "frame " << i;
  EXPECT_EQ(run.totals().failures, static_cast<std::size_t>(std::count_if(run.frames.begin(), run.frames.end(),
                                                                          [](const auto& f) { return f.flagged; })));
}

TEST(Runner, PlausibilityChecks) {
  PlausibilityLimits limits = PlausibilityLimits::fromParameters(ParameterDefaults::builtin().values("plausibility"));
  FrameRegistration good;
  good.converged = true;
  good.inlier_ratio = 0.9;
  good.motion = test::drivingMotion(1.0);
  EXPECT_EQ(implausibility(good, 0.1, limits), "");
  FrameRegistration fast = good;
  fast.motion.translation().x() = 6.0;  // 60 m/s at 10 Hz
  EXPECT_EQ(implausibility(fast, 0.1, limits), "motion");
  EXPECT_EQ(implausibility(fast, 1.0, limits), "");        // 6 m in a second is fine
  EXPECT_EQ(implausibility(fast, 0.0, limits), "motion");  // no time step: 10 Hz assumed
  FrameRegistration spinning = good;
  spinning.motion.linear() = rotationFromRPY({0, 0, 0.5});
  EXPECT_EQ(implausibility(spinning, 0.1, limits), "motion");
  FrameRegistration poor = good;
  poor.inlier_ratio = 0.05;
  EXPECT_EQ(implausibility(poor, 0.1, limits), "fitness");
  FrameRegistration stuck = good;
  stuck.converged = false;
  EXPECT_EQ(implausibility(stuck, 0.1, limits), "unconverged");
  limits.reject_unconverged = false;
  EXPECT_EQ(implausibility(stuck, 0.1, limits), "");
  FrameRegistration nan = good;
  nan.motion.translation().y() = std::nan("");
  EXPECT_EQ(implausibility(nan, 0.1, limits), "diverged");
}

TEST(Runner, OutputFilesParseBackAndMatch) {
  const fs::path scratch = test::scratchDir();
  const std::vector<Pose> truth = test::writeScanFolder(scratch / "drive", StreetScene(), 5, test::drivingMotion(0.5));
  const Recording recording = Recording::open(scratch / "drive");
  RegistrationSetup setup = setUp("pcl-gicp,pcl-icp", {"pcl-icp.max_iterations=40"});
  ResultFolders folders(scratch / "results", {"pcl-gicp", "pcl-icp"}, {"run"});
  const std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, {setup.limits, 0});
  folders.writeAndCommit(recording, runs, setup.limits);

  for (const MethodRun& run : runs) {
    const fs::path dir = scratch / "results" / run.method;
    const std::vector<Pose> kitti = readKittiPoses(dir / "poses_kitti.txt");
    const std::vector<StampedPose> tum = readTumPoses(dir / "poses_tum.txt");
    const std::vector<ThesisPairResult> pairs = readThesisPairFolder(dir / "pairs");
    ASSERT_EQ(kitti.size(), 5u);
    ASSERT_EQ(tum.size(), 5u);
    ASSERT_EQ(pairs.size(), 4u);
    EXPECT_EQ(lines(dir / "poses_tum.txt").front(), "# timestamp tx ty tz qx qy qz qw");
    for (std::size_t i = 0; i < 5; ++i) {
      EXPECT_TRUE(kitti[i].isApprox(run.poses[i], 1e-5)) << run.method << " frame " << i;
      EXPECT_TRUE(tum[i].pose.isApprox(run.poses[i], 1e-5));
      EXPECT_NEAR(tum[i].timestamp, recording.info(i).timestamp, 1e-6);
    }
    for (std::size_t k = 0; k < 4; ++k) {
      EXPECT_EQ(pairs[k].source_id, recording.info(k).id);
      EXPECT_EQ(pairs[k].target_id, recording.info(k + 1).id);
      // T maps frame k's points into frame k+1: inv(P_{k+1}) P_k.
      const Eigen::Matrix4d expected = (kitti[k + 1].inverse() * kitti[k]).matrix();
      EXPECT_TRUE(pairs[k].transform.isApprox(expected, 1e-4)) << pairs[k].transform << "\n" << expected;
      EXPECT_NEAR(pairs[k].fitness, run.frames[k + 1].registration.fitness, 1e-6);
      const Pose true_motion = truth[k].inverse() * truth[k + 1];
      EXPECT_LT(test::translationError(run.frames[k + 1].motion, true_motion), 0.05) << run.method << " pair " << k;
    }
    const std::vector<std::string> csv = lines(dir / "frames.csv");
    ASSERT_EQ(csv.size(), 6u);
    EXPECT_EQ(csv[0],
              "frame_index,frame_id,timestamp,fitness,inlier_ratio,iterations,converged,points_in,points_used,time_ms,"
              "start,flagged,reason");
    for (std::size_t i = 1; i < csv.size(); ++i) {
      std::stringstream row(csv[i]);
      std::vector<std::string> cells;
      for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
      if (csv[i].back() == ',') cells.emplace_back();
      ASSERT_EQ(cells.size(), 13u) << csv[i];
      EXPECT_EQ(std::stoul(cells[0]), i - 1);
      EXPECT_EQ(std::stoi(cells[5]), run.frames[i - 1].registration.iterations);
      EXPECT_EQ(cells[10], run.frames[i - 1].registration.start);
      EXPECT_EQ(cells[11], run.frames[i - 1].flagged ? "1" : "0");
    }
    const nlohmann::json info = nlohmann::json::parse(test::readText(dir / "run.json"));
    EXPECT_EQ(info["method"], run.method);
    EXPECT_EQ(info["recording"]["frames"], 5);
    EXPECT_EQ(info["recording"]["layout"], "scan-folder");
    EXPECT_EQ(info["totals"]["frames"], 5);
    EXPECT_GT(info["totals"]["median_ms"].get<double>(), 0);
    EXPECT_GT(info["totals"]["hz"].get<double>(), 0);
    EXPECT_EQ(info["parameters"], run.parameters);
    EXPECT_FALSE(info["lidarloc_version"].get<std::string>().empty());
  }
  EXPECT_EQ(readKittiPoses(scratch / "results/pcl-icp/poses_kitti.txt").size(), 5u);
  EXPECT_EQ(nlohmann::json::parse(test::readText(scratch / "results/pcl-icp/run.json"))["parameters"]["max_iterations"],
            40);
  // Nothing but the method folders (and the marker of the folder run created) is left behind.
  std::vector<std::string> entries;
  for (const auto& entry : fs::directory_iterator(scratch / "results")) entries.push_back(entry.path().filename());
  std::sort(entries.begin(), entries.end());
  EXPECT_EQ(entries, (std::vector<std::string>{".lidarloc-output.json", "pcl-gicp", "pcl-icp"}));
  for (const char* method : {"pcl-gicp", "pcl-icp"})
    EXPECT_TRUE(fs::exists(scratch / "results" / method / ".lidarloc-output.json")) << method;
}

TEST(Runner, EveryNthFrameIsRegisteredAcrossTheGap) {
  const fs::path scratch = test::scratchDir();
  const std::vector<Pose> truth = test::writeScanFolder(scratch / "drive", StreetScene(), 7, test::drivingMotion(0.5));
  const Recording recording = Recording::open(scratch / "drive");
  RegistrationSetup setup = setUp("lidarloc", {});
  PassOptions options{setup.limits, 0};
  options.every = 3;
  const std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, options);
  ASSERT_EQ(runs.size(), 1u);
  const MethodRun& run = runs[0];
  EXPECT_EQ(run.every, 3u);
  ASSERT_EQ(run.frames.size(), 3u);  // frames 0, 3, 6
  for (std::size_t k = 0; k < run.frames.size(); ++k) {
    EXPECT_EQ(run.frames[k].index, k);
    EXPECT_EQ(run.frames[k].id, recording.info(3 * k).id);
    EXPECT_DOUBLE_EQ(run.frames[k].timestamp, recording.info(3 * k).timestamp);
    if (k == 0) continue;
    EXPECT_FALSE(run.frames[k].flagged) << run.frames[k].reason;
    const Pose true_motion = truth[3 * (k - 1)].inverse() * truth[3 * k];
    EXPECT_LT(test::translationError(run.frames[k].motion, true_motion), 0.05) << "keyframe " << k;
  }
  options.every = 0;
  EXPECT_THROW(registerRecording(recording, setup.tasks, options), Error);
}

TEST(Runner, UncommittedFoldersLeaveNothing) {
  const fs::path results = test::scratchDir() / "results";
  {
    ResultFolders folders(results, {"pcl-icp", "pcl-ndt"}, {"run"});
    // The folders are staged now, with something in them; a failed or interrupted
    // pass destroys them without writeAndCommit.
    std::size_t staged = 0;
    for (const auto& entry : fs::directory_iterator(results))
      if (entry.path().filename().string().find(".partial-") != std::string::npos) {
        std::ofstream(entry.path() / "frames.csv") << "half written\n";
        ++staged;
      }
    ASSERT_EQ(staged, 2u);
  }
  EXPECT_FALSE(fs::exists(results)) << "the results folder this run created is removed again";

  // An earlier run's results stay as they were.
  fs::create_directories(results / "pcl-icp");
  std::ofstream(results / "pcl-icp" / ".lidarloc-output.json")
      << R"({"written_by": "lidarloc", "command": "run", "entries": ["frames.csv"]})";
  std::ofstream(results / "pcl-icp" / "frames.csv") << "earlier run\n";
  { ResultFolders folders(results, {"pcl-icp"}, {"run"}); }
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(results)) left.push_back(entry.path().filename());
  EXPECT_EQ(left, std::vector<std::string>{"pcl-icp"});
  EXPECT_EQ(test::readText(results / "pcl-icp" / "frames.csv"), "earlier run\n");
}

TEST(Runner, PairFilesOfCarlaRecordingsAreInTheNativeFrame) {
  // A CARLA layout: scans and poses left-handed, as the simulator (and thesis) wrote them.
  const fs::path dir = test::scratchDir() / "carla";
  fs::create_directories(dir / "pointclouds");
  fs::create_directories(dir / "actor_transforms");
  const Pose mount = makePose(Eigen::Vector3d(0, 0, 2.0), RollPitchYaw{});
  writeCarlaRelativeTransform(dir / "relative_transform.txt", carlaFromPose(mount));
  const StreetScene scene;
  Pose sensor = makePose(Eigen::Vector3d(-6, 0.5, 0), RollPitchYaw{0, 0, 0.05});
  const Pose motion = makePose(Eigen::Vector3d(0.5, 0.2, 0), RollPitchYaw{0, 0, 2.0 * M_PI / 180});
  std::vector<Pose> truth;
  for (int i = 0; i < 3; ++i) {
    truth.push_back(sensor);
    PointCloud cloud = scene.scan(sensor, 10 + i);
    for (auto& p : cloud.points) p = mirrorY(p);
    char name[32];
    std::snprintf(name, sizeof name, "%06d", 40 + i);
    writePly(dir / "pointclouds" / (std::string(name) + ".ply"), cloud, PlyFormat::BinaryLittleEndian);
    writeCarlaActorTransform(dir / "actor_transforms" / (std::string(name) + ".txt"),
                             {0.05 * i, carlaFromPose(sensor * mount.inverse())});
    sensor = sensor * motion;
  }
  const Recording recording = Recording::open(dir);
  ASSERT_TRUE(recording.nativeFrameLeftHanded());
  RegistrationSetup setup = setUp("pcl-gicp");
  ResultFolders folders(dir.parent_path() / "results", {"pcl-gicp"}, {"run"});
  const std::vector<MethodRun> runs = registerRecording(recording, setup.tasks, {setup.limits, 0});
  folders.writeAndCommit(recording, runs, setup.limits);

  const std::vector<ThesisPairResult> pairs = readThesisPairFolder(dir.parent_path() / "results/pcl-gicp/pairs");
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].source_id, 40);
  EXPECT_EQ(pairs[0].target_id, 41);
  const Eigen::Matrix4d s = Eigen::Vector4d(1, -1, 1, 1).asDiagonal();
  const Eigen::Matrix4d native_truth = s * (truth[1].inverse() * truth[0]).matrix() * s;
  const Eigen::Vector3d translation_error = (pairs[0].transform - native_truth).topRightCorner<3, 1>();
  EXPECT_LT(translation_error.norm(), 0.05);
  // The pair undoes the +2 degree turn (-2 degrees in lidarloc's frame); mirroring y
  // flips the sign of a yaw, so CARLA's frame reads +2 degrees.
  EXPECT_NEAR(std::atan2(pairs[0].transform(1, 0), pairs[0].transform(0, 0)), 2.0 * M_PI / 180, 0.003);
  // The trajectory starts at the first ground-truth pose, in lidarloc's frame.
  EXPECT_TRUE(runs[0].poses[0].isApprox(truth[0], 1e-5));
}

TEST(Parameters, OverridesFromYamlJsonAndAssignments) {
  const fs::path dir = test::scratchDir();
  std::ofstream(dir / "params.yaml") << "pcl-icp:\n  max_iterations: 12\n  initial_guess: identity\n"
                                        "plausibility:\n  reject_unconverged: false\n  max_speed_mps: 25\n";
  std::ofstream(dir / "params.json") << R"({"pcl-ndt": {"resolution": 2}})";
  ParameterOverrides overrides;
  overrides.addFile(dir / "params.yaml");
  overrides.addFile(dir / "params.json");
  overrides.addAssignment("pcl-icp.max_correspondence_distance=0.8");
  overrides.addAssignment("pcl-icp.max_iterations=20");
  RegistrationSetup setup = setUpRegistration({"pcl-icp", "pcl-ndt"}, overrides);
  const nlohmann::json icp = setup.tasks[0].method->parameters();
  EXPECT_EQ(icp["max_iterations"], 20);  // --set comes after the file
  EXPECT_EQ(icp["initial_guess"], "identity");
  EXPECT_DOUBLE_EQ(icp["max_correspondence_distance"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(icp["source_voxel_size"].get<double>(),
                   ParameterDefaults::builtin().values("pcl-icp")["source_voxel_size"].get<double>());
  EXPECT_DOUBLE_EQ(setup.tasks[1].method->parameters()["resolution"].get<double>(), 2.0);
  EXPECT_FALSE(setup.limits.reject_unconverged);
  EXPECT_DOUBLE_EQ(setup.limits.max_speed_mps, 25);
  EXPECT_NE(overrides.origin("pcl-icp").find("params.yaml"), std::string::npos);
  EXPECT_NE(overrides.origin("pcl-icp").find("--set"), std::string::npos);
}

TEST(Parameters, MistakesAreReportedWithTheirOrigin) {
  const fs::path dir = test::scratchDir();
  auto message = [](auto&& action) {
    try {
      action();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { ParameterOverrides().addAssignment("max_iterations=3"); }).find("SECTION.NAME=VALUE"),
            std::string::npos);
  ParameterOverrides typo;
  typo.addAssignment("pcl-gicp.voxel=0.3");
  EXPECT_NE(message([&] { setUpRegistration({"pcl-icp"}, typo); }).find("--set: pcl-gicp: unknown parameter 'voxel'"),
            std::string::npos);
  ParameterOverrides section;
  std::ofstream(dir / "bad.json") << R"({"pcl-icpp": {"max_iterations": 3}})";
  section.addFile(dir / "bad.json");
  EXPECT_NE(message([&] { setUpRegistration({"pcl-icp"}, section); }).find("unknown section 'pcl-icpp'"),
            std::string::npos);
  ParameterOverrides type;
  type.addAssignment("plausibility.reject_unconverged=maybe");
  EXPECT_NE(message([&] { setUpRegistration({"pcl-icp"}, type); }).find("expects true or false"), std::string::npos);
  std::ofstream(dir / "broken.yaml") << "pcl-icp: [1, 2\n";
  EXPECT_NE(message([&] { ParameterOverrides().addFile(dir / "broken.yaml"); }).find("broken.yaml"), std::string::npos);
  EXPECT_THROW(parseMethodList("pcl-icp,pcl-icp"), Error);
  EXPECT_THROW(parseMethodList("pcl-icp,,pcl-ndt"), Error);
  EXPECT_THROW(parseMethodList("kiss-icp"), Error);
  EXPECT_EQ(parseMethodList("all"), registrationMethods());
}

}  // namespace

namespace lidarloc {
namespace {

// Hostile configuration files end in an error naming the file, never in a stack
// overflow or an allocation without bound.
TEST(Parameters, HostileConfigFilesNameTheFile) {
  const fs::path dir = test::scratchDir();
  struct Case {
    std::string name, text, expected;
  };
  std::string laughs = "a: &a [x, x, x, x, x, x, x, x, x]\n";
  for (char c = 'b'; c <= 'j'; ++c)
    laughs += std::string(1, c) + ": &" + c + " [*" + char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) + ", *" +
              char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) +
              ", *" + char(c - 1) + "]\n";
  const std::vector<Case> cases = {
      {"deep.yaml", "pcl-icp: " + std::string(100000, '[') + std::string(100000, ']') + "\n", "deep.yaml"},
      {"deep.json", std::string(100000, '[') + std::string(100000, ']'), "nested deeper than 64"},
      {"laughs.yaml", laughs, "more than 100000 values"},
      {"self.yaml", "pcl-icp: &loop\n  max_iterations: *loop\n", "self.yaml"},
      {"huge.yaml", "pcl-icp:\n  max_correspondence_distance: 1e400\n", "pcl-icp.max_correspondence_distance"},
      {"huge.json", R"({"pcl-icp": {"max_correspondence_distance": 1e400}})", "number overflow"},
  };
  for (const Case& c : cases) {
    std::ofstream(dir / c.name) << c.text;
    try {
      ParameterOverrides overrides;
      overrides.addFile(dir / c.name);
      setUpRegistration({"pcl-icp"}, overrides);
      ADD_FAILURE() << c.name << ": no error";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find((dir / c.name).string()), std::string::npos) << c.name << ": " << message;
      EXPECT_NE(message.find(c.expected), std::string::npos) << c.name << ": " << message;
    }
  }
}

TEST(Parameters, RatiosLieBetweenZeroAndOne) {
  for (const char* value : {"1.5", "-0.1"}) {
    ParameterOverrides overrides;
    overrides.addAssignment(std::string("plausibility.min_inlier_ratio=") + value);
    try {
      setUpRegistration({"pcl-icp"}, overrides);
      ADD_FAILURE() << value;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("is outside its range [0, 1]"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace lidarloc
