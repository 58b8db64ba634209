// The viewer: its data layer (results folders, frames.csv, the downsampled map), its
// model driven without a window and, under Xvfb, the real window: a scripted screenshot
// checked region by region.
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "app/viewer/layout.h"
#include "app/viewer/metrics_table.h"
#include "app/viewer/plot_range.h"
#include "app/viewer/palette.h"
#include "app/viewer/run_data.h"
#include "app/viewer/scan_store.h"
#include "app/viewer/viewer_model.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/scan_io.h"
#include "test_support.h"
#include "viz/image.h"

namespace lidarloc {
namespace {
namespace fs = std::filesystem;
using viewer::Layout;
using viewer::Rect;

constexpr int kFrames = 8;
constexpr const char* kFramesHeader =
    "frame_index,frame_id,timestamp,fitness,inlier_ratio,iterations,converged,points_in,points_used,time_ms,flagged,"
    "reason\n";

Pose groundTruth(int i) { return makePose(Eigen::Vector3d(3.0 * i, 0.2 * i, 1.8), RollPitchYaw{0, 0, 0.03 * i}); }

// A street: ground, two facades and a row of poles, seen from each ground-truth pose.
void writeRecording(const fs::path& root) {
  std::vector<Eigen::Vector3f> world;
  for (float x = -20; x < 60; x += 0.7f)
    for (float y = -10; y <= 10; y += 0.7f) world.emplace_back(x, y, 0.f);
  for (float x = -20; x < 60; x += 0.4f)
    for (float z = 0; z < 6; z += 0.4f) world.emplace_back(x, -10.f, z), world.emplace_back(x, 10.f, z);
  for (float x = -20; x < 60; x += 8)
    for (float z = 0; z < 5; z += 0.1f) world.emplace_back(x, 5.f, z);
  fs::create_directories(root / "scans");
  std::vector<Pose> poses;
  for (int i = 0; i < kFrames; ++i) {
    const Pose pose = groundTruth(i);
    poses.push_back(pose);
    PointCloud scan;
    for (const Eigen::Vector3f& p : world) {
      const Eigen::Vector3d local = pose.inverse() * p.cast<double>();
      if (local.head<2>().norm() > 30) continue;
      scan.points.push_back(local.cast<float>());
      scan.intensity.push_back(p.z() / 6.f);
    }
    char name[32];
    std::snprintf(name, sizeof name, "%06d.ply", i);
    writePly(root / "scans" / name, scan, PlyFormat::BinaryLittleEndian);
  }
  writeKittiPoses(root / "poses.txt", poses);
}

// Two methods: one drifting sideways, one exact; frame 5 of the first is flagged.
void writeResults(const fs::path& root) {
  for (const std::string method : {"drifting", "exact"}) {
    const fs::path dir = root / method;
    fs::create_directories(dir);
    std::vector<Pose> poses;
    std::ofstream csv(dir / "frames.csv");
    csv << kFramesHeader;
    for (int i = 0; i < kFrames; ++i) {
      Pose p = groundTruth(i);
      if (method == "drifting") p.translation().y() += 0.15 * i * i;
      poses.push_back(p);
      const bool flagged = method == "drifting" && i == 5;
      csv << i << "," << i << "," << 0.1 * i << ",0.02,0.9," << 10 + i << ",1,5000,4000,12.5," << flagged << ","
          << (flagged ? "fitness" : "") << "\n";
    }
    writeKittiPoses(dir / "poses_kitti.txt", poses);
    std::ofstream(dir / "run.json")
        << R"({"method":")" << method
        << R"(","parameters":{},"totals":{"frames":8,"median_ms":12.5,"hz":80,"failures":0}})";
  }
}

bool haveXvfb() { return std::system("command -v xvfb-run >/dev/null 2>&1") == 0; }

// Runs the viewer (or `lidarloc view` when through_cli) under its own Xvfb server.
int runUnderXvfb(const std::string& args, const fs::path& log, bool through_cli = false) {
  const std::string exe = through_cli ? std::string(LIDARLOC_CLI) + " view" : std::string(LIDARLOC_VIEWER);
  const std::string cmd = "xvfb-run -a -s '-screen 0 1400x900x24' " + exe + " " + args + " >" + log.string() +
                          ".out 2>" + log.string() + ".err";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Png {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  const std::uint8_t* at(int x, int y) const { return &rgb[(static_cast<std::size_t>(y) * width + x) * 3]; }
};

Png readPng(const fs::path& path) {
  if (!fs::exists(path)) return {};
  viz::Image image = viz::readPng(path);
  return {image.width, image.height, std::move(image.rgb)};
}

// Share of the pixels of rect within tolerance of colour (0..255 per channel).
double share(const Png& png, const Rect& r, std::array<int, 3> color, int tolerance) {
  std::size_t hits = 0, total = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x, ++total) {
      const std::uint8_t* p = png.at(x, y);
      if (std::abs(p[0] - color[0]) <= tolerance && std::abs(p[1] - color[1]) <= tolerance &&
          std::abs(p[2] - color[2]) <= tolerance)
        ++hits;
    }
  return total ? static_cast<double>(hits) / total : 0.0;
}

std::array<int, 3> bytes(viz::Color c) {
  return {static_cast<int>(c.r * 255 + 0.5f), static_cast<int>(c.g * 255 + 0.5f), static_cast<int>(c.b * 255 + 0.5f)};
}

TEST(ViewerData, ReadsResultsAndRecording) {
  const fs::path dir = test::scratchDir();
  writeRecording(dir / "rec");
  writeResults(dir / "results");
  const viewer::ViewerData data = viewer::loadViewerData(dir / "results", dir / "rec");
  ASSERT_EQ(data.methods.size(), 2u);
  EXPECT_EQ(data.methods[0].name, "drifting");
  EXPECT_EQ(data.frameCount(), static_cast<std::size_t>(kFrames));
  EXPECT_TRUE(data.hasScans());
  ASSERT_TRUE(data.hasReference());
  EXPECT_NEAR((data.reference[3].translation() - groundTruth(3).translation()).norm(), 0.0, 1e-5);
  ASSERT_EQ(data.methods[0].reports.size(), static_cast<std::size_t>(kFrames));
  EXPECT_TRUE(data.methods[0].reports[5].flagged);
  EXPECT_EQ(data.methods[0].reports[5].reason, "fitness");
  EXPECT_EQ(data.methods[0].reports[4].iterations, 14);
  EXPECT_EQ(data.methods[0].run_info["totals"]["hz"], 80);
}

TEST(ViewerData, ReadsASlamRunsAcceptedLoopClosures) {
  const fs::path dir = test::scratchDir();
  writeRecording(dir / "rec");
  writeResults(dir / "results");
  std::ofstream(dir / "results" / "exact" / "loops.csv")
      << "query_frame,match_frame,accepted,verdict\n6,1,1,accepted\n7,2,0,too few inliers\n";
  const viewer::ViewerData data = viewer::loadViewerData(dir / "results", dir / "rec");
  ASSERT_EQ(data.methods.size(), 2u);
  EXPECT_TRUE(data.methods[0].loop_closures.empty());
  EXPECT_EQ(data.methods[1].loop_closures, (std::vector<std::pair<std::size_t, std::size_t>>{{6, 1}}));

  std::ofstream(dir / "results" / "exact" / "loops.csv") << "query_frame,match_frame,accepted\n" << kFrames << ",1,1\n";
  const std::string error = test::errorOf([&] { viewer::loadViewerData(dir / "results", dir / "rec"); });
  EXPECT_NE(error.find("loops.csv"), std::string::npos) << error;
  EXPECT_NE(error.find("has " + std::to_string(kFrames) + " poses"), std::string::npos) << error;
}

TEST(ViewerData, EvaluatesAgainstTheRecordingForTheMetricsTable) {
  const fs::path dir = test::scratchDir();
  writeRecording(dir / "rec");
  writeResults(dir / "results");
  const viewer::ViewerData data = viewer::loadViewerData(dir / "results", dir / "rec");
  ASSERT_TRUE(data.evaluation_error.empty()) << data.evaluation_error;
  ASSERT_EQ(data.ate_errors.size(), 2u);
  // The exact method's errors vanish; the drifting one's grow with its drift 0.15 i^2.
  EXPECT_NEAR(data.ate_errors[1][7], 0.0, 1e-4);
  EXPECT_NEAR(data.ate_errors[0][7], 0.15 * 49, 1e-3);
  const viewer::MetricsTable table = viewer::metricsTable(data);
  ASSERT_EQ(table.methods, (std::vector<std::string>{"drifting", "exact"}));
  const auto row = std::find(table.rows.begin(), table.rows.end(), "ATE RMSE [m]") - table.rows.begin();
  ASSERT_LT(static_cast<std::size_t>(row), table.rows.size());
  EXPECT_GT(std::stod(table.cells[row][0]), 1.0);
  EXPECT_EQ(table.cells[row][1], "0.000");
  EXPECT_EQ(table.best[row], (std::vector<std::size_t>{1}));  // the exact method's, marked best
  EXPECT_NE(table.source.find("computed here"), std::string::npos) << table.source;

  // A metrics.json of `lidarloc eval` beside the results is shown instead.
  std::ofstream(dir / "results/metrics.json")
      << R"({"methods":[{"method":"exact","ate":{"translation_m":{"rmse":0.25}}}]})";
  const viewer::MetricsTable from_file = viewer::metricsTable(viewer::loadViewerData(dir / "results", dir / "rec"));
  EXPECT_EQ(from_file.cells[row][1], "0.250");
  EXPECT_EQ(from_file.cells[row][0], "-");
  EXPECT_TRUE(from_file.best[row].empty());  // one value has nothing to be best against
  EXPECT_EQ(from_file.source, "from " + (dir / "results/metrics.json").string());
}

TEST(ViewerData, RejectsInconsistentInput) {
  const fs::path dir = test::scratchDir();
  writeRecording(dir / "rec");
  writeResults(dir / "results");
  // One pose too few for the recording (frames.csv gone, so the poses are what is compared).
  fs::remove(dir / "results/exact/frames.csv");
  std::vector<Pose> poses = readKittiPoses(dir / "results/exact/poses_kitti.txt");
  poses.pop_back();
  writeKittiPoses(dir / "results/exact/poses_kitti.txt", poses);
  try {
    viewer::loadViewerData(dir / "results", dir / "rec");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir / "results/exact/poses_kitti.txt");
    EXPECT_NE(std::string(e.what()).find("7 poses"), std::string::npos) << e.what();
  }
  EXPECT_THROW(viewer::loadViewerData(dir / "rec", dir / "rec"), InputError);  // no method folders
}

// A ROS bag file is a recording to view alone, and the one a run names in run.json.
TEST(ViewerData, ReadsARosBagAloneAndTheBagARunWasMadeOn) {
  const fs::path bag = fs::path(LIDARLOC_TEST_SOURCE_DIR) / "fuzz/seeds/ros1_bag/carla_bz2.bag";
  const viewer::ViewerData alone = viewer::loadViewerData(bag, {});
  ASSERT_TRUE(alone.recording);
  EXPECT_EQ(alone.recording->layout(), lidarloc::Layout::Ros1Bag);
  EXPECT_TRUE(alone.hasScans());
  EXPECT_EQ(alone.reference.size(), 3u);

  const fs::path dir = test::scratchDir();
  fs::create_directories(dir / "results/m");
  writeKittiPoses(dir / "results/m/poses_kitti.txt", std::vector<Pose>(3, Pose::Identity()));
  std::ofstream(dir / "results/m/run.json") << nlohmann::json{{"recording", {{"path", bag.string()}}}}.dump();
  const viewer::ViewerData run = viewer::loadViewerData(dir / "results", {});
  ASSERT_TRUE(run.recording);
  EXPECT_EQ(run.recording->root(), bag);
  EXPECT_THROW(viewer::loadViewerData(bag, bag), InputError);
}

TEST(ViewerData, FrameReportErrorsNameLineAndColumn) {
  const fs::path dir = test::scratchDir();
  std::ofstream(dir / "frames.csv") << kFramesHeader << "0,0,0.0,0.1,0.9,5,1,10,8,3.5,0,\n"
                                    << "1,1,0.1,abc,0.9,5,1,10,8,3.5,0,\n";
  try {
    viewer::readFrameReports(dir / "frames.csv");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3u);
    EXPECT_NE(std::string(e.what()).find("fitness"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "bad_header.csv") << "frame_index,frame_id\n";
  EXPECT_THROW(viewer::readFrameReports(dir / "bad_header.csv"), InputError);
}

// ------------------------------------------------------------------ the model
using viewer::CameraMode;
using viewer::PointColoring;
using viewer::ViewerCommand;
using viewer::ViewerModel;

// Frames 0.1 s apart, as a 10 Hz recording; two methods.
ViewerModel tenHertzModel(std::size_t frames) {
  std::vector<double> times;
  for (std::size_t i = 0; i < frames; ++i) times.push_back(100.0 + 0.1 * static_cast<double>(i));
  return ViewerModel(times, 2);
}

TEST(ViewerModel, StepsStopPlaybackAndStayWithinTheRecording) {
  ViewerModel model = tenHertzModel(25);
  model.rebuild.scene = false;
  model.apply(ViewerCommand::TogglePlay);
  ASSERT_TRUE(model.playing());
  model.apply(ViewerCommand::StepForward);
  EXPECT_FALSE(model.playing());
  EXPECT_EQ(model.current(), 1u);
  EXPECT_TRUE(model.rebuild.scene);
  model.apply(ViewerCommand::LongStepForward);
  EXPECT_EQ(model.current(), 11u);
  model.apply(ViewerCommand::LongStepForward);
  model.apply(ViewerCommand::LongStepForward);
  EXPECT_EQ(model.current(), 24u);  // the last frame, not past it
  model.apply(ViewerCommand::StepBack);
  EXPECT_EQ(model.current(), 23u);
  model.apply(ViewerCommand::LongStepBack);
  model.apply(ViewerCommand::LongStepBack);
  model.apply(ViewerCommand::LongStepBack);
  EXPECT_EQ(model.current(), 0u);
  model.apply(ViewerCommand::LastFrame);
  EXPECT_EQ(model.current(), 24u);
  model.seek(3);
  EXPECT_EQ(model.current(), 3u);
}

TEST(ViewerModel, PlaybackFollowsTheRecordingsTimeAtItsSpeedAndStopsAtTheEnd) {
  ViewerModel model = tenHertzModel(30);
  EXPECT_EQ(model.advance(1.0), std::nullopt);  // not playing: nothing moves
  EXPECT_EQ(model.current(), 0u);
  model.setPlaying(true);
  EXPECT_EQ(model.advance(0.25), std::optional<std::size_t>(3));  // at 1x, frame 2 is due; 3 is read ahead
  EXPECT_EQ(model.current(), 2u);
  model.apply(ViewerCommand::Faster);
  EXPECT_STREQ(viewer::kPlaybackSpeedNames[model.speedIndex()], "2x");
  model.advance(0.25);  // 0.5 s of the recording later
  EXPECT_EQ(model.current(), 7u);
  for (int i = 0; i < 10; ++i) model.apply(ViewerCommand::Faster);
  EXPECT_STREQ(viewer::kPlaybackSpeedNames[model.speedIndex()], "8x");
  for (int i = 0; i < 10; ++i) model.apply(ViewerCommand::Slower);
  EXPECT_STREQ(viewer::kPlaybackSpeedNames[model.speedIndex()], "0.25x");
  model.setSpeedIndex(viewer::kRealTimeSpeed);
  EXPECT_EQ(model.advance(10.0), std::nullopt);
  EXPECT_EQ(model.current(), 29u);
  EXPECT_FALSE(model.playing());
}

TEST(ViewerModel, FirstFrameWhilePlayingPlaysOnFromThere) {
  ViewerModel model = tenHertzModel(30);
  model.setPlaying(true);
  model.advance(2.0);
  ASSERT_EQ(model.current(), 20u);
  model.apply(ViewerCommand::FirstFrame);
  EXPECT_TRUE(model.playing());
  model.advance(0.05);
  EXPECT_EQ(model.current(), 0u);  // playback's clock went back with the frame
  model.advance(0.1);
  EXPECT_EQ(model.current(), 1u);
}

TEST(ViewerModel, SelectionAndDisplayMarkWhatMustBeRebuilt) {
  ViewerModel model = tenHertzModel(5);
  auto settle = [&] { model.rebuild = {false, false, false, false, false}; };
  settle();
  model.choose(1);
  EXPECT_EQ(model.chosen(), 1u);
  EXPECT_TRUE(model.rebuild.scene);
  settle();
  model.choose(2);  // past the last method
  EXPECT_EQ(model.chosen(), 1u);
  EXPECT_FALSE(model.rebuild.scene);
  model.setMethodVisible(0, false);
  EXPECT_FALSE(model.methodVisible(0));
  EXPECT_TRUE(model.rebuild.scene);
  settle();
  model.apply(ViewerCommand::CycleColoring);
  EXPECT_EQ(model.display.coloring, PointColoring::Intensity);
  EXPECT_TRUE(model.rebuild.map_colors && model.rebuild.scene);
  model.apply(ViewerCommand::CycleColoring);
  model.apply(ViewerCommand::CycleColoring);
  EXPECT_EQ(model.display.coloring, PointColoring::Height);
  settle();
  model.apply(ViewerCommand::FollowCamera);
  EXPECT_EQ(model.cameraMode(), CameraMode::Follow);
  EXPECT_TRUE(model.rebuild.main_camera);
  EXPECT_FALSE(model.rebuild.pair_camera);
  model.apply(ViewerCommand::ResetCameras);
  EXPECT_TRUE(model.rebuild.pair_camera);
  settle();
  model.jumpTo(0);  // already there
  EXPECT_FALSE(model.rebuild.scene);
}

TEST(ViewerModel, TogglesSaveAndQuit) {
  ViewerModel model = tenHertzModel(3);
  model.apply(ViewerCommand::ToggleMap);
  EXPECT_FALSE(model.display.show_map);
  model.apply(ViewerCommand::SwapViews);
  EXPECT_TRUE(model.display.views_swapped);
  model.apply(ViewerCommand::ToggleHelp);
  EXPECT_TRUE(model.display.show_help);
  EXPECT_FALSE(model.takeSaveRequest());
  model.apply(ViewerCommand::SaveView);
  EXPECT_TRUE(model.takeSaveRequest());
  EXPECT_FALSE(model.takeSaveRequest());  // once per request
  EXPECT_FALSE(model.quitRequested());
  model.apply(ViewerCommand::Quit);
  EXPECT_TRUE(model.quitRequested());
  EXPECT_THROW(ViewerModel({}, 1), std::invalid_argument);
}

TEST(ViewerMap, VoxelGridKeepsOnePointPerVoxel) {
  PointCloud cloud;
  for (int i = 0; i < 1000; ++i) {
    cloud.points.emplace_back(0.01f * (i % 10), 0.01f * (i / 100), 5.f + 0.0004f * i);  // all in one 0.5 m voxel
    cloud.intensity.push_back(1.f);
  }
  cloud.points.emplace_back(3.f, 0.f, 0.f);
  cloud.intensity.push_back(2.f);
  viewer::VoxelDownsampler grid(0.5);
  viewer::MapCloud map;
  EXPECT_EQ(grid.add(cloud, Pose::Identity(), map, 100), 2u);
  // The same points moved by 10 m fall into new voxels; again unchanged, none.
  Pose shifted = Pose::Identity();
  shifted.translation() = Eigen::Vector3d(10, 0, 0);
  EXPECT_EQ(grid.add(cloud, shifted, map, 100), 2u);
  EXPECT_EQ(grid.add(cloud, shifted, map, 100), 0u);
  ASSERT_EQ(map.points.size(), 4u);
  EXPECT_FLOAT_EQ(map.points[3].x(), 13.f);
  EXPECT_FLOAT_EQ(map.intensity[3], 2.f);
}

// What the pair view and the playing scan draw: the first point of each voxel, with
// its own intensity and time.
TEST(ViewerMap, ThinnedCloudKeepsTheFirstPointOfEveryVoxel) {
  PointCloud cloud;
  const Eigen::Vector3f points[] = {{0.1f, 0.1f, 0.1f},  {0.4f, 0.2f, 0.3f},  {0.6f, 0.1f, 0.1f},
                                    {0.15f, 0.1f, 0.1f}, {-0.1f, 0.1f, 0.1f}, {0.7f, 0.4f, 0.2f}};
  for (int i = 0; i < 6; ++i) {
    cloud.points.push_back(points[i]);
    cloud.intensity.push_back(static_cast<float>(i));
    cloud.time.push_back(-0.01f * static_cast<float>(i));
  }
  const PointCloud kept = viewer::thinned(cloud, 0.5);
  ASSERT_EQ(kept.size(), 3u);  // voxels (0,0,0), (1,0,0), (-1,0,0)
  const int first[] = {0, 2, 4};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(kept.points[k], points[first[k]]) << k;
    EXPECT_EQ(kept.intensity[k], static_cast<float>(first[k])) << k;
    EXPECT_EQ(kept.time[k], -0.01f * static_cast<float>(first[k])) << k;
  }
  EXPECT_TRUE(viewer::thinned(PointCloud{}, 0.5).empty());
  // The map's coarser copy for playback, the same way.
  const viewer::MapCloud map{cloud.points, cloud.intensity};
  const viewer::MapCloud coarse = viewer::thinned(map, 0.5);
  EXPECT_EQ(coarse.points, kept.points);
  EXPECT_EQ(coarse.intensity, kept.intensity);
}

TEST(ViewerMap, BuildsInTheBackgroundFromTheRecording) {
  const fs::path dir = test::scratchDir();
  writeRecording(dir / "rec");
  const Recording rec = Recording::open(dir / "rec");
  std::vector<Pose> poses;
  for (const FrameInfo& f : rec.frames()) poses.push_back(*f.ground_truth);
  viewer::MapOptions options;
  options.voxel_size = 1.0;
  options.max_frames = 4;
  viewer::MapBuilder builder(rec, poses, options);
  builder.wait();
  EXPECT_EQ(builder.framesDone(), 4u);
  EXPECT_TRUE(builder.error().empty());
  const auto map = builder.snapshot(nullptr);
  ASSERT_GT(map->points.size(), 1000u);
  // The street is static: mapped points lie on its ground, facades or poles.
  for (const Eigen::Vector3f& p : map->points) {
    const bool on_structure =
        std::abs(p.z()) < 1e-3 || std::abs(std::abs(p.y()) - 10) < 1e-3 || std::abs(p.y() - 5) < 1e-3;
    ASSERT_TRUE(on_structure) << p.transpose();
  }
}

TEST(ViewerMap, ShowsThePriorMapALocalizeRunNamesAroundThePath) {
  const fs::path dir = test::scratchDir();
  writeRecording(dir / "rec");
  writeResults(dir / "results");
  // A map with a wall beside the path (x 0..21 m) and one 500 m away.
  PriorMap prior;
  prior.resolution = 0.5;
  prior.frame = "test world";
  prior.source = {{"kind", "test"}};
  for (float z = 0; z < 5; z += 0.5f)
    for (float x = -10; x < 30; x += 0.5f)
      prior.cloud.points.emplace_back(x, 12.f, z), prior.cloud.points.emplace_back(x, 500.f, z);
  prior.cloud.intensity.assign(prior.cloud.points.size(), 1.f);
  writePriorMap(prior, dir / "map", {"test"});
  // run.json of a localize run names it; the viewer finds it there.
  nlohmann::json run = readJsonFile(dir / "results/exact/run.json");
  run["parameters"]["map"] = priorMapRunEntry(dir / "map", prior);
  std::ofstream(dir / "results/exact/run.json") << run.dump();
  const viewer::ViewerData data = viewer::loadViewerData(dir / "results", dir / "rec");
  EXPECT_EQ(data.prior_map, fs::absolute(dir / "map").lexically_normal());
  // --prior-map must name a map.
  EXPECT_THROW(viewer::loadViewerData(dir / "results", dir / "rec", {}, dir / "rec"), InputError);

  viewer::MapBuilder builder(data.prior_map, data.reference, viewer::MapOptions{});
  builder.wait();
  EXPECT_TRUE(builder.error().empty()) << builder.error();
  const auto map = builder.snapshot(nullptr);
  std::size_t near = 0;
  for (const Eigen::Vector3f& p : map->points) {
    EXPECT_FLOAT_EQ(p.y(), 12.f) << "only the part near the path";
    near += 1;
  }
  EXPECT_EQ(near, 80u * 10u);
  // Without a path (a recording of scans alone) the whole map is shown.
  viewer::MapBuilder whole(data.prior_map, {}, viewer::MapOptions{});
  whole.wait();
  EXPECT_EQ(whole.snapshot(nullptr)->points.size(), 2u * 80u * 10u);
}

class ViewerWindow : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!haveXvfb()) GTEST_SKIP() << "xvfb-run not installed";
    dir_ = test::scratchDir();
    writeRecording(dir_ / "rec");
    writeResults(dir_ / "results");
  }
  fs::path dir_;
};

TEST_F(ViewerWindow, ScriptedScreenshotShowsPanelsAndScene) {
  const std::string args = (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() +
                           " --frame 4 --size 1200x760 --color scan --screenshot " + (dir_ / "shot.png").string() +
                           " --exit";
  ASSERT_EQ(runUnderXvfb(args, dir_ / "viewer"), 0) << test::readText(dir_ / "viewer.err");
  const Png png = readPng(dir_ / "shot.png");
  ASSERT_EQ(png.width, 1200);
  ASSERT_EQ(png.height, 760);
  const Layout layout = viewer::layoutFor(1200, 760);
  const std::array<int, 3> panel = {viewer::kPanelBackground[0], viewer::kPanelBackground[1],
                                    viewer::kPanelBackground[2]};
  // The control panel's background, and text on it (not one flat colour).
  const double panel_share = share(png, layout.controls, panel, 1);
  EXPECT_GT(panel_share, 0.3);
  EXPECT_LT(panel_share, 0.98);
  EXPECT_GT(share(png, layout.timeline, panel, 1), 0.02);
  // The 3D view: white background with the map, the scan in the chosen method's
  // colour and the reference trajectory in black.
  const Rect view = {layout.view.x + 2, layout.view.y + 30, layout.view.width - 4, layout.view.height - 34};
  const double white = share(png, view, {255, 255, 255}, 2);
  EXPECT_GT(white, 0.3);
  EXPECT_LT(white, 0.97);
  EXPECT_GT(share(png, view, bytes(viewer::methodColor(0)), 12), 0.001);
  EXPECT_GT(share(png, view, {0, 0, 0}, 30), 0.0005);
  // The pair view: both scans, each in its colour.
  const Rect pair = {layout.pair.x + 2, layout.pair.y + 30, layout.pair.width - 4, layout.pair.height - 34};
  EXPECT_GT(share(png, pair, bytes(viewer::scanColor(0)), 12), 0.001);
  EXPECT_GT(share(png, pair, bytes(viewer::scanColor(1)), 12), 0.001);
}

// The viewer's PNGs follow the rules of every --out: a user's file, a link and an input
// are refused before the window opens (and --force does not reach into an input); a
// PNG lidarloc wrote is replaced, and --force replaces a user's file outside the inputs.
TEST_F(ViewerWindow, PngsNeverReplaceUserFilesLinksOrInputs) {
  const std::string base = (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() + " --size 800x500";
  std::ofstream(dir_ / "holiday.png") << "\x89PNG\r\n\x1a\n a user's picture";
  fs::create_symlink(dir_ / "holiday.png", dir_ / "link.png");
  const std::string poses = test::readText(dir_ / "rec/poses.txt");
  ASSERT_FALSE(poses.empty());
  const std::vector<std::pair<std::string, std::string>> refused = {
      {" --screenshot " + (dir_ / "holiday.png").string(), "lidarloc did not write it"},
      {" --save-view " + (dir_ / "link.png").string() + " --force", "symbolic link"},
      {" --save-pair " + (dir_ / "rec/poses.txt").string() + " --force", "an input of this command"},
      {" --screenshot " + (dir_ / "results").string(), "an input of this command"},
  };
  for (std::size_t i = 0; i < refused.size(); ++i) {
    const fs::path log = dir_ / ("refused" + std::to_string(i));
    EXPECT_EQ(runUnderXvfb(base + refused[i].first + " --exit", log), 1) << refused[i].first;
    EXPECT_NE(test::readText(log.string() + ".err").find(refused[i].second), std::string::npos)
        << refused[i].first << "\n"
        << test::readText(log.string() + ".err");
  }
  EXPECT_EQ(test::readText(dir_ / "holiday.png"), "\x89PNG\r\n\x1a\n a user's picture");
  EXPECT_EQ(test::readText(dir_ / "rec/poses.txt"), poses);
  EXPECT_TRUE(fs::is_symlink(dir_ / "link.png"));

  const std::string shot = " --screenshot " + (dir_ / "shot.png").string() + " --exit";
  ASSERT_EQ(runUnderXvfb(base + shot, dir_ / "first"), 0) << test::readText(dir_ / "first.err");
  ASSERT_EQ(runUnderXvfb(base + shot, dir_ / "again"), 0) << test::readText(dir_ / "again.err");
  ASSERT_EQ(
      runUnderXvfb(base + " --force --screenshot " + (dir_ / "holiday.png").string() + " --exit", dir_ / "forced"), 0)
      << test::readText(dir_ / "forced.err");
  EXPECT_EQ(readPng(dir_ / "holiday.png").width, 800);
}

TEST_F(ViewerWindow, LidarlocViewStartsTheViewer) {
  // Options before and after RESULTS reach the viewer unchanged.
  const std::string args = "--frame 2 " + (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() +
                           " --save-view " + (dir_ / "view.png").string() + " --exit --stats";
  ASSERT_EQ(runUnderXvfb(args, dir_ / "cli", /*through_cli=*/true), 0) << test::readText(dir_ / "cli.err");
  EXPECT_NE(test::readText(dir_ / "cli.err").find("at frame 2;"), std::string::npos)
      << test::readText(dir_ / "cli.err");
  const Png png = readPng(dir_ / "view.png");
  const Layout layout = viewer::layoutFor(1600, 1000);
  EXPECT_EQ(png.width, layout.view.width);
  EXPECT_GT(png.height, layout.view.height / 2);
}

// Drives the real window with synthetic X input: a key saves the view, a mouse drag
// orbits the camera, Right steps a frame, Ctrl+Q quits.
TEST_F(ViewerWindow, MouseOrbitsAndKeysStepSaveAndQuit) {
  if (std::system("command -v xdotool >/dev/null 2>&1") != 0) GTEST_SKIP() << "xdotool not installed";
  const fs::path work = dir_ / "session";
  fs::create_directories(work);
  std::ofstream(work / "drive.sh")
      << "set -e\ncd '" << work.string() << "'\n"
      << "'" << LIDARLOC_VIEWER << "' '" << (dir_ / "results").string() << "' --gt '" << (dir_ / "rec").string()
      << "' --frame 3 --camera free --size 1200x760 & viewer=$!\n"
         "save() {  # P, then wait for the file and rename it\n"
         "  xdotool key p\n"
         "  for i in $(seq 100); do [ -f lidarloc-view-$1.png ] && break; sleep 0.1; done\n"
         "  sleep 0.2; mv lidarloc-view-$1.png $2\n"
         "}\n"
         "win=$(xdotool search --sync --name 'lidarloc view' | head -1)\n"
         "sleep 1.5\n"
         "save 000003 first.png\n"
         "save 000003 again.png\n"
         "xdotool mousemove --window $win 600 200 mousedown 1 mousemove --window $win 700 260 sleep 0.2 "
         "mousemove --window $win 800 300 sleep 0.2 mouseup 1\n"
         "sleep 0.5\n"
         "save 000003 orbited.png\n"
         "xdotool key Right\n"
         "save 000004 stepped.png\n"
         "xdotool key ctrl+q\n"
         "wait $viewer\n";
  const std::string cmd = "timeout 120 xvfb-run -a -s '-screen 0 1400x900x24' bash " + (work / "drive.sh").string() +
                          " >" + (work / "log.out").string() + " 2>" + (work / "log.err").string();
  const int status = std::system(cmd.c_str());
  ASSERT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 0) << test::readText(work / "log.err");
  const Png first = readPng(work / "first.png"), again = readPng(work / "again.png");
  const Png orbited = readPng(work / "orbited.png"), stepped = readPng(work / "stepped.png");
  ASSERT_GT(first.width, 0);
  ASSERT_EQ(first.rgb.size(), orbited.rgb.size());
  ASSERT_EQ(first.rgb.size(), again.rgb.size());
  ASSERT_GT(stepped.width, 0);
  auto changed = [](const Png& a, const Png& b) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < a.rgb.size(); i += 3)
      if (std::abs(a.rgb[i] - b.rgb[i]) + std::abs(a.rgb[i + 1] - b.rgb[i + 1]) +
              std::abs(a.rgb[i + 2] - b.rgb[i + 2]) >
          30)
        ++n;
    return static_cast<double>(n) / (a.rgb.size() / 3);
  };
  EXPECT_LT(changed(first, again), 0.001);   // nothing moves on its own
  EXPECT_GT(changed(first, orbited), 0.02);  // the drag turned the camera
}

// The pair view of the viewer (GLX window) and the alignment figure of `lidarloc
// render` (OSMesa) come from the same viz scene: their content agrees.
TEST_F(ViewerWindow, PairViewAgreesWithRenderedAlignmentFigure) {
  const std::string viewer_args = (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() +
                                  " --frame 4 --method drifting --save-pair " + (dir_ / "pair.png").string() +
                                  " --exit";
  ASSERT_EQ(runUnderXvfb(viewer_args, dir_ / "viewer"), 0) << test::readText(dir_ / "viewer.err");
  const std::string render_args = "-q render " + (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() +
                                  " --pair 3 --size 1200x600 --out " + (dir_ / "figures").string();
  ASSERT_EQ(test::runCli(render_args, dir_ / "render"), 0) << test::readText(dir_ / "render.err");
  const Png viewer_pair = readPng(dir_ / "pair.png");
  const Png figure = readPng(dir_ / "figures" / "09_alignment_drifting.png");
  ASSERT_GT(viewer_pair.width, 0);
  ASSERT_GT(figure.width, 0);
  // Before above after in the viewer; before left of after in the figure.
  const Rect viewer_panels[2] = {{0, 0, viewer_pair.width, viewer_pair.height / 2},
                                 {0, viewer_pair.height / 2, viewer_pair.width, viewer_pair.height / 2}};
  const Rect figure_panels[2] = {{0, 0, figure.width / 2, figure.height},
                                 {figure.width / 2, 0, figure.width / 2, figure.height}};
  const auto target = bytes(viewer::scanColor(0)), source = bytes(viewer::scanColor(1));
  for (int panel = 0; panel < 2; ++panel) {
    const double vt = share(viewer_pair, viewer_panels[panel], target, 40);
    const double vs = share(viewer_pair, viewer_panels[panel], source, 40);
    const double ft = share(figure, figure_panels[panel], target, 40);
    const double fs = share(figure, figure_panels[panel], source, 40);
    ASSERT_GT(vt, 0.002) << "panel " << panel;
    ASSERT_GT(vs, 0.002) << "panel " << panel;
    ASSERT_GT(ft, 0.002) << "panel " << panel;
    ASSERT_GT(fs, 0.002) << "panel " << panel;
    // The same scans in the same colours: the same mix of the two.
    EXPECT_NEAR(vt / (vt + vs), ft / (ft + fs), 0.12) << "panel " << panel;
  }
}

// Coloured by height, the map and the current scan would look alike: by default the
// scan is drawn in the colour of the method that places it; --scan-like-map turns
// that off.
TEST_F(ViewerWindow, CurrentScanStandsOutInItsMethodsColour) {
  const std::string base = (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() + " --frame 4 --save-view ";
  ASSERT_EQ(runUnderXvfb(base + (dir_ / "own.png").string() + " --exit", dir_ / "own"), 0)
      << test::readText(dir_ / "own.err");
  ASSERT_EQ(runUnderXvfb(base + (dir_ / "like_map.png").string() + " --scan-like-map --exit", dir_ / "like"), 0)
      << test::readText(dir_ / "like.err");
  const Png own = readPng(dir_ / "own.png"), like_map = readPng(dir_ / "like_map.png");
  ASSERT_GT(own.width, 0);
  ASSERT_EQ(own.rgb.size(), like_map.rgb.size());
  const Rect all = {0, 30, own.width, own.height - 30};
  const double own_share = share(own, all, bytes(viewer::methodColor(0)), 12);
  EXPECT_GT(own_share, 0.002);
  EXPECT_GT(own_share, 3 * share(like_map, all, bytes(viewer::methodColor(0)), 12));
}

// A saved pair view (before above after) shows the target and the source scan, each in
// its colour, in both panels.
void expectBothScansInBothPanels(const Png& pair) {
  const auto target = bytes(viewer::scanColor(0)), source = bytes(viewer::scanColor(1));
  for (int panel = 0; panel < 2; ++panel) {
    const Rect rect = {0, panel * pair.height / 2, pair.width, pair.height / 2};
    EXPECT_GT(share(pair, rect, target, 40), 0.002) << "panel " << panel;
    EXPECT_GT(share(pair, rect, source, 40), 0.002) << "panel " << panel;
  }
}

// X (or --swap-views) puts the pair view in the large place: it is saved at the 3D
// view's size and still shows both scans in both panels.
TEST_F(ViewerWindow, PairViewCanBeEnlarged) {
  const std::string args = (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() +
                           " --frame 4 --size 1200x760 --swap-views --save-pair " + (dir_ / "pair.png").string() +
                           " --exit";
  ASSERT_EQ(runUnderXvfb(args, dir_ / "viewer"), 0) << test::readText(dir_ / "viewer.err");
  const Png pair = readPng(dir_ / "pair.png");
  const Layout layout = viewer::layoutFor(1200, 760);
  EXPECT_EQ(pair.width, layout.view.width);
  EXPECT_GT(pair.height, layout.view.height / 2);
  expectBothScansInBothPanels(pair);
}

// Played from the first frame (which has no pair) to the end, the pair view shows the
// last pair: both scans in both panels.
TEST_F(ViewerWindow, PairViewHasContentAfterPlayback) {
  const std::string args = (dir_ / "results").string() + " --gt " + (dir_ / "rec").string() + " --play --save-pair " +
                           (dir_ / "pair.png").string() + " --exit";
  ASSERT_EQ(runUnderXvfb(args, dir_ / "viewer"), 0) << test::readText(dir_ / "viewer.err");
  const Png pair = readPng(dir_ / "pair.png");
  ASSERT_GT(pair.width, 0);
  expectBothScansInBothPanels(pair);
}

TEST(ViewerWithoutDisplay, ExitsPointingToRender) {
  const fs::path dir = test::scratchDir();
  writeResults(dir / "results");
  const std::string cmd = "env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(LIDARLOC_VIEWER) + " " +
                          (dir / "results").string() + " 2>" + (dir / "err.txt").string();
  const int status = std::system(cmd.c_str());
  EXPECT_NE(WEXITSTATUS(status), 0);
  EXPECT_NE(test::readText(dir / "err.txt").find("lidarloc render"), std::string::npos)
      << test::readText(dir / "err.txt");
}

TEST(ViewerPlots, ErrorPlotsGoLogWhenOneMethodDiverged) {
  const std::vector<double> centimetres = {0.01, 0.02, 0.03, std::nan("")};
  const std::vector<double> similar = {0.02, 0.05, 0.04, 0.03};
  const std::vector<double> diverged = {0.1, 2.0, 40.0, 80.0};
  const auto linear = viewer::plotRange({&centimetres, &similar}, true);
  ASSERT_TRUE(linear);
  EXPECT_FALSE(linear->log);
  EXPECT_LT(linear->lo, 0.01);
  EXPECT_GT(linear->hi, 0.05);
  EXPECT_NEAR(linear->fraction(0.03), (0.03 - linear->lo) / (linear->hi - linear->lo), 1e-12);

  const auto spread = viewer::plotRange({&centimetres, &diverged}, true);
  ASSERT_TRUE(spread);
  ASSERT_TRUE(spread->log);
  EXPECT_GT(spread->hi, 80.0);
  EXPECT_LT(spread->lo, 0.01);
  // The centimetre method keeps a visible share of the height (linear: under 0.04 %).
  EXPECT_GT(spread->fraction(0.03) - spread->fraction(0.01), 0.1);
  EXPECT_DOUBLE_EQ(spread->fraction(0.0), 0.0);

  EXPECT_FALSE(viewer::plotRange({&centimetres, &diverged}, false)->log);  // other plots stay linear
  const std::vector<double> none = {std::nan("")};
  EXPECT_FALSE(viewer::plotRange({&none}, true));
}

}  // namespace
}  // namespace lidarloc
