// Prior maps and localization in them: map files, survey and recording maps, tracking,
// starts from a guess, bridging and reacquiring, a map of one drive used by another,
// the shared MulRan keyframes, and the CLI.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <sstream>
#include <unordered_map>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/localization/global_search.h"
#include "pipeline/localization/localizer.h"
#include "pipeline/localization/map_building.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/simulation/simulation.h"
#include "tests/mesh_distance.h"
#include "tests/test_support.h"
#include "pipeline/geometry/angles.h"

using namespace lidarloc;
namespace fs = std::filesystem;

namespace {

const std::string kTinyTown = std::string(LIDARLOC_TEST_DATA_DIR) + "/towns/tiny.json";
constexpr double kHoleRadius = 35;

std::shared_ptr<const sim::Town> tinyTown() {
  static const auto town = std::make_shared<const sim::Town>(sim::loadTown(kTinyTown));
  return town;
}

std::shared_ptr<const sim::Town> idealTinyTown() {
  static const auto town = std::make_shared<const sim::Town>(sim::loadTown(kTinyTown, std::nullopt, true));
  return town;
}

sim::SimulationConfig driveConfig(std::uint64_t traffic_seed) {
  sim::SimulationConfig c;
  c.town = kTinyTown;
  c.seed = 7;
  c.traffic_seed = traffic_seed;
  c.frames = 60;
  c.traffic_cars = 6;
  c.lidar = sim::lidarPreset("hdl64");
  return c;
}

const PriorMap& tinySurvey() {
  static const PriorMap map = surveyMap(*tinyTown(), {});
  return map;
}

const ParameterDefaults& defaults() { return ParameterDefaults::builtin(); }
LocalizationParams defaultParams() { return LocalizationParams::fromParameters(defaults().values("localize")); }

std::unique_ptr<MapLocalizer> makeLocalizer(const PriorMap& map, const LocalizationParams& params = defaultParams()) {
  return std::make_unique<MapLocalizer>(map, params, defaults().values("lidarloc"),
                                        PlausibilityLimits::fromParameters(defaults().values("plausibility")));
}

struct Track {
  std::vector<double> errors;      // position error per frame [m]
  std::vector<double> yaw_errors;  // [deg]
  std::vector<std::string> flags;
  double rmse() const {
    double sum = 0;
    for (double e : errors) sum += e * e;
    return std::sqrt(sum / static_cast<double>(errors.size()));
  }
  double max() const { return *std::max_element(errors.begin(), errors.end()); }
  std::size_t flagged() const {
    return static_cast<std::size_t>(std::count_if(flags.begin(), flags.end(), [](auto& f) { return !f.empty(); }));
  }
};

double yawError(const Pose& a, const Pose& b) {
  return rotationAngle(a.linear().transpose() * b.linear()) / kRadiansPerDegree;
}

// Localizes a simulated drive; `scan_of` may replace a frame's scan.
Track trackDrive(const sim::Simulation& drive, MapLocalizer& localizer, const Pose& start,
                 const std::function<PointCloud(std::size_t, PointCloud)>& scan_of = {}) {
  Track track;
  for (std::size_t k = 0; k < drive.frameCount(); ++k) {
    const double stamp = drive.frameTimestamp(k);
    PointCloud scan = drive.scan(k);
    if (scan_of) scan = scan_of(k, std::move(scan));
    const LocalizedFrame f = localizer.localize(scan, stamp, k == 0 ? std::optional<Pose>(start) : std::nullopt);
    const Pose truth = drive.sensorPose(stamp);
    track.errors.push_back((f.pose.translation() - truth.translation()).norm());
    track.yaw_errors.push_back(yawError(f.pose, truth));
    track.flags.push_back(f.flag);
  }
  return track;
}

const sim::Simulation& tinyDrive() {
  static const sim::Simulation drive(tinyTown(), driveConfig(1));
  return drive;
}

}  // namespace

// ---------------------------------------------------------------- map files
TEST(PriorMapFiles, RoundTripKeepsPointsAndDescription) {
  const fs::path dir = test::scratchDir() / "map";
  PriorMap map;
  map.cloud.points = {{1, 2, 3}, {-4.5f, 5.25f, 0.125f}};
  map.cloud.intensity = {0.5f, 0.25f};
  map.resolution = 0.5;
  map.frame = "test frame";
  map.source = {{"kind", "test"}};
  writePriorMap(map, dir, {"map", {}, false});
  EXPECT_TRUE(isPriorMapFolder(dir));
  const PriorMap back = readPriorMap(dir);
  EXPECT_EQ(back.cloud.points, map.cloud.points);
  EXPECT_EQ(back.cloud.intensity, map.cloud.intensity);
  EXPECT_EQ(back.resolution, 0.5);
  EXPECT_EQ(back.frame, "test frame");
  EXPECT_EQ(back.source["kind"], "test");
  const nlohmann::json info = readPriorMapInfo(dir);
  EXPECT_EQ(info["points"], 2);
  EXPECT_FLOAT_EQ(info["bounds"]["min"][0].get<float>(), -4.5f);
  EXPECT_FLOAT_EQ(info["bounds"]["max"][2].get<float>(), 3.0f);
}

TEST(PriorMapFiles, BrokenMapsNameTheFileAndTheProblem) {
  const fs::path dir = test::scratchDir() / "map";
  PriorMap map;
  map.cloud.points = {{1, 2, 3}};
  map.cloud.intensity = {0};
  map.resolution = 0.5;
  map.frame = "f";
  writePriorMap(map, dir, {"map", {}, false});
  const std::string json_text = test::readText(dir / "map.json");
  auto rewrite = [&](const std::string& from, const std::string& to) {
    std::string text = json_text;
    text.replace(text.find(from), from.size(), to);
    std::ofstream(dir / "map.json") << text;
  };
  rewrite("\"points\": 1", "\"points\": 2");
  EXPECT_NE(test::errorOf([&] { readPriorMap(dir); }).find("holds 1 points but"), std::string::npos);
  rewrite("\"format_version\": 1", "\"format_version\": 9");
  EXPECT_NE(test::errorOf([&] { readPriorMap(dir); }).find("format_version 9 is not supported"), std::string::npos);
  rewrite("\"resolution_m\": 0.5", "\"resolution_m\": -1");
  EXPECT_NE(test::errorOf([&] { readPriorMap(dir); }).find("resolution_m must be a positive number"),
            std::string::npos);
  fs::remove(dir / "map.json");
  EXPECT_NE(test::errorOf([&] { readPriorMap(dir); }).find("map.json: missing"), std::string::npos);
  EXPECT_NE(test::errorOf([&] { readPriorMap(dir / "nowhere"); }).find("is not a map folder"), std::string::npos);
}

TEST(PriorMapFiles, EmptyMapIsNotWritten) {
  const fs::path dir = test::scratchDir() / "map";
  EXPECT_NE(test::errorOf([&] {
              writePriorMap(PriorMap{}, dir, {"map", {}, false});
            }).find("no points"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir));
}

// ---------------------------------------------------------------- survey maps
// The survey lies on the town's surfaces, holds what the drive's scans see, and leaves
// out what no street sees.
TEST(SurveyMap, LiesOnTheTownAndCoversWhatTheDriveSees) {
  const PriorMap& map = tinySurvey();
  ASSERT_GT(map.cloud.size(), 10000u);
  const test::SurfaceDistance distance(tinyTown()->mesh());
  for (std::size_t i = 0; i < map.cloud.size(); i += 97)
    ASSERT_LT(distance(map.cloud.points[i].cast<double>()), map.resolution / 2)
        << "map point " << i << " is off the surfaces";

  // Scan points of a drive without traffic, in the world frame, find the map near them.
  sim::SimulationConfig config = driveConfig(1);
  config.traffic_cars = 0;
  config.frames = 12;
  const sim::Simulation drive(tinyTown(), config);
  std::unordered_map<std::uint64_t, int> cells;
  auto cell = [](const Eigen::Vector3f& p) {
    const auto c = [](float v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v)) + 100000);
    };
    return c(p.x()) << 42 | c(p.y()) << 21 | c(p.z());
  };
  for (const Eigen::Vector3f& p : map.cloud.points) cells[cell(p)] = 1;
  std::size_t near = 0, total = 0;
  for (std::size_t k : {0u, 11u}) {
    const PointCloud scan = drive.scan(k);
    const Pose pose = drive.sensorPose(drive.frameTimestamp(k));
    for (std::size_t i = 0; i < scan.size(); i += 11, ++total)
      near += cells.count(cell((pose.cast<float>() * scan.points[i]).eval()));
  }
  EXPECT_GT(static_cast<double>(near) / total, 0.97)
      << near << " of " << total << " scan points have map points in their 1 m cell";

  EXPECT_EQ(map.source["kind"], "survey");
}

TEST(SurveyMap, LeavesOutSurfacesAboveTheHeightLimit) {
  SurveyMapOptions options;
  options.max_height = 6;
  const PriorMap low = surveyMap(*tinyTown(), options);
  std::size_t near_limit = 0;
  for (const Eigen::Vector3f& p : low.cloud.points) {
    const double height = p.z() - tinyTown()->groundHeight(p.x(), p.y());
    ASSERT_LT(height, options.max_height + options.resolution) << p.transpose();
    near_limit += height > options.max_height - 1 ? 1 : 0;
  }
  EXPECT_GT(near_limit, 100u) << "walls should reach the limit";
  EXPECT_LT(low.cloud.size(), tinySurvey().cloud.size());
}

// ---------------------------------------------------------------- tracking
TEST(Localize, TracksADriveInTheSurveyMapToCentimetres) {
  const sim::Simulation& drive = tinyDrive();
  auto localizer = makeLocalizer(tinySurvey());
  const Track track = trackDrive(drive, *localizer, drive.sensorPose(drive.frameTimestamp(0)));
  EXPECT_EQ(track.flagged(), 0u);
  // Measured 5.1 cm RMSE, 8.8 cm at most: the drive's sensor has its calibration error
  // and sees into crowns and hedges, the survey map is of the ideal surfaces (2.3 and
  // 3.9 cm in the ideal world).
  EXPECT_LT(track.rmse(), 0.08);
  EXPECT_LT(track.max(), 0.15);
  EXPECT_LT(*std::max_element(track.yaw_errors.begin(), track.yaw_errors.end()), 0.3);
  EXPECT_GT(drive.egoDistance(drive.frameTimestamp(drive.frameCount() - 1)), 20.0) << "the drive should move";
}

TEST(Localize, StartsFromAGuessMetresAndDegreesOff) {
  const sim::Simulation& drive = tinyDrive();
  const Pose truth = drive.sensorPose(drive.frameTimestamp(0));
  const Pose guess = makePose(truth.translation() + Eigen::Vector3d(1.5, -1.0, 0.3),
                              RollPitchYaw{0, 0, rpyFromRotation(truth.linear()).yaw + 8 * kRadiansPerDegree});
  auto localizer = makeLocalizer(tinySurvey());
  const LocalizedFrame first = localizer->localize(drive.scan(0), drive.frameTimestamp(0), guess);
  EXPECT_LT((first.pose.translation() - truth.translation()).norm(), 0.1);
  EXPECT_LT(yawError(first.pose, truth), 0.5);
  EXPECT_TRUE(first.flag.empty());
}

// No prior at all: the place search over the whole map finds the start, and the
// registration of its candidates picks the right one by a clear margin.
TEST(Localize, GlobalStartFindsTheDriveWithoutAPrior) {
  const sim::Simulation& drive = tinyDrive();
  const GlobalSearch search(tinySurvey());
  ASSERT_GT(search.places(), 500u);
  const PointCloud scan = drive.scan(0);
  std::vector<Pose> hypotheses;
  for (const GlobalSearch::Candidate& c : search.candidates(scan, kGlobalStartCandidates)) hypotheses.push_back(c.pose);
  ASSERT_EQ(hypotheses.size(), kGlobalStartCandidates);
  auto localizer = makeLocalizer(tinySurvey());
  const LocalizedFrame first = localizer->start(scan, drive.frameTimestamp(0), hypotheses);
  const Pose truth = drive.sensorPose(drive.frameTimestamp(0));
  EXPECT_LT((first.pose.translation() - truth.translation()).norm(), 0.1);
  EXPECT_LT(yawError(first.pose, truth), 0.5);
  const MapLocalizer::StartReport& report = localizer->startReport();
  EXPECT_EQ(report.hypotheses, kGlobalStartCandidates);
  EXPECT_GT(report.inlier_ratio - report.runner_up_inlier_ratio, 0.15);
}

// The grid is sized by the map's dense part: a stray point 20 km away changes nothing
// (it once sized a 3.5 GB grid), and a dense map larger than the search covers is
// refused naming the map, before anything that large is allocated.
TEST(GlobalSearch, FarOutliersDoNotSizeTheGrid) {
  const GlobalSearch plain(tinySurvey());
  PriorMap stray = tinySurvey();
  stray.cloud.points.emplace_back(20000.0f, -20000.0f, 3.0f);
  stray.cloud.intensity.push_back(0);
  const GlobalSearch with_stray(stray);
  EXPECT_EQ(with_stray.places(), plain.places());

  PriorMap far_apart;
  far_apart.folder = "far-apart-map";
  for (const float corner : {0.0f, 9000.0f})
    for (int i = 0; i < 400; ++i) {
      far_apart.cloud.points.emplace_back(corner + 0.5f * (i % 20), corner + 0.5f * (i / 20), 0.0f);
      far_apart.cloud.intensity.push_back(0);
    }
  const std::string error = test::errorOf([&] { GlobalSearch search(far_apart); });
  EXPECT_NE(error.find("far-apart-map"), std::string::npos) << error;
  EXPECT_NE(error.find("9010 x 9010 m"), std::string::npos) << error;
}

// Two rooms alike, but in the first a van-sized box is parked 2 m to the right of the
// place the scan is taken from. The box's top (2.1 m) lies in the place search's band,
// but an HDL-64's top beam (+2 degrees) passes below it there, and the box hides what
// lies behind it (nothing: the room is longer than the search looks). The search must
// not count that as "no structure", or the room without the box wins.
TEST(GlobalSearch, NearStructureAboveTheTopBeamIsNotCountedAgainstThePlace) {
  const Eigen::AlignedBox3f room(Eigen::Vector3f(-12, -45, 0), Eigen::Vector3f(20, 14, 6));
  const Eigen::AlignedBox3f van(Eigen::Vector3f(-6, -3.5f, 0), Eigen::Vector3f(6, -2, 2.1f));
  const float twin_offset = 100;
  PriorMap map;
  map.resolution = 0.25;
  auto add = [&](float x, float y, float z) {
    for (float offset : {0.0f, twin_offset}) {
      map.cloud.points.emplace_back(x + offset, y, z);
      map.cloud.intensity.push_back(0);
    }
  };
  for (float x = room.min().x(); x <= room.max().x(); x += 0.25f)
    for (float y = room.min().y(); y <= room.max().y(); y += 0.25f) {
      const bool on_wall =
          x == room.min().x() || x + 0.25f > room.max().x() || y == room.min().y() || y + 0.25f > room.max().y();
      add(x, y, 0);
      if (on_wall)
        for (float z = 0.25f; z <= room.max().z(); z += 0.25f) add(x, y, z);
      if (van.min().x() <= x && x <= van.max().x() && van.min().y() <= y && y <= van.max().y())
        for (float z = 0.25f; z <= van.max().z(); z += 0.25f) {
          map.cloud.points.emplace_back(x, y, z);
          map.cloud.intensity.push_back(0);
        }
    }
  // The scan from (0, 0), 1.75 m up, heading +x: 64 beams from -24.8 to +2 degrees.
  const Eigen::Vector3f sensor(0, 0, 1.75f);
  PointCloud scan;
  for (int beam = 0; beam < 64; ++beam) {
    const double elevation = (-24.8 + 26.8 * beam / 63.0) * kRadiansPerDegree;
    for (int step = 0; step < 1800; ++step) {
      const double azimuth = step * 0.2 * kRadiansPerDegree;
      const Eigen::Vector3f d = Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                std::cos(elevation) * std::sin(azimuth), std::sin(elevation))
                                    .cast<float>();
      float range = std::numeric_limits<float>::infinity();
      // Leaving the room: the exit distance of the ray from inside the box `room`.
      for (int axis = 0; axis < 3; ++axis)
        if (d[axis] != 0)
          range = std::min(range, ((d[axis] > 0 ? room.max()[axis] : room.min()[axis]) - sensor[axis]) / d[axis]);
      // Entering the van: the slab method.
      float enter = 0, leave = range;
      for (int axis = 0; axis < 3; ++axis) {
        const float a = (van.min()[axis] - sensor[axis]) / d[axis], b = (van.max()[axis] - sensor[axis]) / d[axis];
        enter = std::max(enter, std::min(a, b));
        leave = std::min(leave, std::max(a, b));
      }
      if (enter <= leave) range = enter;
      scan.points.push_back(range * d);
      scan.intensity.push_back(0);
    }
  }
  const GlobalSearch search(map);
  const std::vector<GlobalSearch::Candidate> best = search.candidates(scan, 1);
  ASSERT_EQ(best.size(), 1u);
  EXPECT_LT(best[0].pose.translation().head<2>().norm(), 1.5) << best[0].pose.translation().transpose();
  EXPECT_LT(yawError(best[0].pose, Pose::Identity()), 4.0);
}

// A start is taken only when it matches clearly better than any other place: in a map
// of two identical towns side by side, the scan fits both, and the start is refused.
TEST(Localize, AStartThatFitsTwoPlacesAlikeIsRefused) {
  const sim::Simulation& drive = tinyDrive();
  const PointCloud scan = drive.scan(0);
  const Pose truth = drive.sensorPose(drive.frameTimestamp(0));
  const Eigen::Vector3d twin_offset(1000, 0, 0);
  PriorMap twins = tinySurvey();
  const std::size_t n = twins.cloud.size();
  for (std::size_t i = 0; i < n; ++i) {
    twins.cloud.points.push_back(twins.cloud.points[i] + twin_offset.cast<float>());
    twins.cloud.intensity.push_back(twins.cloud.intensity[i]);
  }
  Pose near_truth = truth;
  near_truth.translation() += Eigen::Vector3d(0.6, -0.4, 0);
  Pose near_twin = near_truth;
  near_twin.translation() += twin_offset;
  const std::vector<Pose> hypotheses = {near_truth, near_twin};

  auto ambiguous = makeLocalizer(twins);
  const std::string message = test::errorOf([&] { ambiguous->start(scan, drive.frameTimestamp(0), hypotheses); });
  EXPECT_NE(message.find("the start is ambiguous"), std::string::npos) << message;
  // In the town alone the same two hypotheses give a clear start (the other is off the map).
  auto clear = makeLocalizer(tinySurvey());
  const LocalizedFrame first = clear->start(scan, drive.frameTimestamp(0), hypotheses);
  EXPECT_LT((first.pose.translation() - truth.translation()).norm(), 0.1);
  EXPECT_GT(clear->startReport().inlier_ratio - clear->startReport().runner_up_inlier_ratio, 0.15);
}

TEST(Localize, StartFarFromTheMapFailsWithAClearMessage) {
  const sim::Simulation& drive = tinyDrive();
  auto localizer = makeLocalizer(tinySurvey());
  const Pose nowhere = makePose({5000, 5000, 0}, RollPitchYaw{0, 0, 0});
  const std::string message =
      test::errorOf([&] { localizer->localize(drive.scan(0), drive.frameTimestamp(0), nowhere); });
  EXPECT_NE(message.find("does not match the map around the start pose"), std::string::npos) << message;
}

// The points of scan k on the road surface (found from the truth).
PointCloud roadOnly(const sim::Simulation& drive, std::size_t k, const PointCloud& scan) {
  const Eigen::Isometry3f pose = drive.sensorPose(drive.frameTimestamp(k)).cast<float>();
  PointCloud road;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3f w = pose * scan.points[i];
    if (std::abs(w.z() - tinyTown()->groundHeight(w.x(), w.y())) > 0.08) continue;
    road.points.push_back(scan.points[i]);
    road.intensity.push_back(scan.intensity[i]);
    road.time.push_back(scan.time[i]);
  }
  return road;
}

// A first scan of the road alone lies on the map at the start, but pins nothing down.
TEST(Localize, StartOnTheRoadAloneIsRefusedAsUnconstrained) {
  const sim::Simulation& drive = tinyDrive();
  auto localizer = makeLocalizer(tinySurvey());
  const std::string message = test::errorOf([&] {
    localizer->localize(roadOnly(drive, 0, drive.scan(0)), drive.frameTimestamp(0),
                        drive.sensorPose(drive.frameTimestamp(0)));
  });
  EXPECT_NE(message.find("pins its position down too weakly"), std::string::npos) << message;
}

// Road-only scans fit the map under any horizontal shift: they are not accepted but
// bridged.
TEST(Localize, DoesNotAcceptScansOfTheRoadAlone) {
  const sim::Simulation& drive = tinyDrive();
  auto localizer = makeLocalizer(tinySurvey());
  const std::size_t first_road_only = 20, road_only = 5;
  const Track track =
      trackDrive(drive, *localizer, drive.sensorPose(drive.frameTimestamp(0)), [&](std::size_t k, PointCloud scan) {
        if (k < first_road_only || k >= first_road_only + road_only) return scan;
        return roadOnly(drive, k, scan);
      });
  for (std::size_t k = 0; k < first_road_only; ++k) EXPECT_EQ(track.flags[k], "") << k;
  for (std::size_t k = first_road_only; k < first_road_only + road_only; ++k) EXPECT_EQ(track.flags[k], "bridged") << k;
  // The odometry drifts on the road alone too; the map takes over again within a second.
  const std::size_t back = first_road_only + road_only + 10;
  for (std::size_t k = back; k < track.flags.size(); ++k) {
    EXPECT_EQ(track.flags[k], "") << k;
    EXPECT_LT(track.errors[k], 0.1) << k;
  }
}

// A drive that leaves the map (here: the map lacks everything within kHoleRadius of
// the second half of the route) is bridged by the odometry, then lost, and its error
// stays that of the odometry.
// In the ideal world: the hole in the map begins about 20 m from the start, and in the
// real one (crowns and hedges as volumes, relief) only 18 % of the first scan lies on
// what is left of the map, below the 30 % a start needs.
TEST(Localize, BridgesWhereTheMapEnds) {
  sim::SimulationConfig config = driveConfig(1);
  config.frames = 150;
  config.ideal = true;
  const sim::Simulation drive(idealTinyTown(), config);
  std::vector<Eigen::Vector2d> stretch;
  for (std::size_t k = 80; k < 150; ++k)
    stretch.push_back(drive.sensorPose(drive.frameTimestamp(k)).translation().head<2>());
  const PriorMap survey = surveyMap(*idealTinyTown(), {});
  PriorMap map;
  map.resolution = survey.resolution;
  for (std::size_t i = 0; i < survey.cloud.size(); ++i) {
    const Eigen::Vector2d p = survey.cloud.points[i].head<2>().cast<double>();
    if (std::all_of(stretch.begin(), stretch.end(), [&](const auto& s) { return (p - s).norm() > kHoleRadius; })) {
      map.cloud.points.push_back(survey.cloud.points[i]);
      map.cloud.intensity.push_back(0);
    }
  }
  auto localizer = makeLocalizer(map);
  const Track track = trackDrive(drive, *localizer, drive.sensorPose(drive.frameTimestamp(0)));
  for (std::size_t k = 0; k < 30; ++k) EXPECT_EQ(track.flags[k], "") << k;
  const auto first_lost =
      static_cast<std::size_t>(std::find(track.flags.begin(), track.flags.end(), "lost") - track.flags.begin());
  ASSERT_LT(first_lost + 40, track.flags.size()) << "the drive should leave the map";
  const auto lost_after = static_cast<std::size_t>(defaultParams().lost_after);
  for (std::size_t k = first_lost - lost_after; k < first_lost; ++k) EXPECT_EQ(track.flags[k], "bridged") << k;
  // Where there is no map, the search for it must not invent a match.
  for (std::size_t k = first_lost; k < track.flags.size(); ++k) EXPECT_EQ(track.flags[k], "lost") << k;
  EXPECT_LT(track.max(), 0.3);
}

// ---------------------------------------------------------------- recording maps
class RecordingMap : public ::testing::Test {
 protected:
  // A drive on disk, in the test's own scratch folder (ctest runs the tests of this
  // suite in parallel processes).
  static fs::path recording() {
    const fs::path dir = test::scratchDir() / "drive";
    sim::SimulationConfig config = driveConfig(1);
    config.traffic_cars = 10;
    config.format = PlyFormat::BinaryLittleEndian;
    sim::simulate(config, dir, {"simulate", {}, false});
    return dir;
  }
  static std::vector<std::optional<Pose>> truth(const Recording& r) {
    std::vector<std::optional<Pose>> poses;
    for (const FrameInfo& f : r.frames()) poses.push_back(f.ground_truth);
    return poses;
  }
};

// Map voxels inside the traffic's boxes (at any frame time) are mostly removed; the
// static world keeps nearly all of its voxels.
TEST_F(RecordingMap, RemovesWhatMovedAndKeepsTheStaticWorld) {
  const Recording rec = Recording::open(recording());
  RecordingMapOptions options;
  options.remove_moving = false;
  const PriorMap all = mapFromRecording(rec, truth(rec), options);
  options.remove_moving = true;
  RecordingMapStats stats;
  const PriorMap kept = mapFromRecording(rec, truth(rec), options, &stats);
  EXPECT_EQ(stats.frames, rec.size());
  EXPECT_EQ(all.cloud.size(), kept.cloud.size() + stats.removed_voxels);

  const sim::Simulation drive(tinyTown(), [] {
    sim::SimulationConfig c = driveConfig(1);
    c.traffic_cars = 10;
    return c;
  }());
  std::vector<std::vector<sim::TrafficCar>> traffic;
  for (std::size_t k = 0; k < drive.frameCount(); ++k) traffic.push_back(drive.traffic(drive.frameTimestamp(k)));
  auto inTraffic = [&](const Eigen::Vector3f& p) {
    for (const auto& cars : traffic)
      for (const sim::TrafficCar& car : cars) {
        const Eigen::Vector3d q = car.pose.inverse() * p.cast<double>();
        if (std::abs(q.x()) < car.size.x() / 2 + 0.3 && std::abs(q.y()) < car.size.y() / 2 + 0.3 && q.z() > 0.3 &&
            q.z() < car.size.z() + 0.3)
          return true;
      }
    return false;
  };
  auto count = [&](const PriorMap& map) {
    std::pair<std::size_t, std::size_t> moving_static{0, 0};
    for (const Eigen::Vector3f& p : map.cloud.points) (inTraffic(p) ? moving_static.first : moving_static.second)++;
    return moving_static;
  };
  const auto [moving_all, static_all] = count(all);
  const auto [moving_kept, static_kept] = count(kept);
  ASSERT_GT(moving_all, 200u) << "the drive should see moving cars";
  EXPECT_LT(static_cast<double>(moving_kept), 0.5 * moving_all) << moving_kept << " of " << moving_all;
  EXPECT_GT(static_cast<double>(static_kept), 0.97 * static_all) << static_kept << " of " << static_all;
}

// A map made from one drive localizes the same route driven again among other traffic
// with another LIDAR.
TEST_F(RecordingMap, MapOfOneDriveLocalizesAnotherWithOtherTrafficAndLidar) {
  const Recording rec = Recording::open(recording());
  const PriorMap map = mapFromRecording(rec, truth(rec), {});
  sim::SimulationConfig config = driveConfig(2);
  config.traffic_cars = 10;
  config.lidar = sim::lidarPreset("os1-64");
  config.frames = 50;
  const sim::Simulation second(tinyTown(), config);
  auto localizer = makeLocalizer(map);
  const Track track = trackDrive(second, *localizer, second.sensorPose(second.frameTimestamp(0)));
  EXPECT_EQ(track.flagged(), 0u);
  EXPECT_LT(track.rmse(), 0.05);
  EXPECT_LT(track.max(), 0.15);
}

TEST_F(RecordingMap, NeedsAPoseForSomeFrame) {
  const Recording rec = Recording::open(recording());
  const std::vector<std::optional<Pose>> none(rec.size());
  EXPECT_NE(test::errorOf([&] { mapFromRecording(rec, none, {}); }).find("no frame has a pose"), std::string::npos);
  EXPECT_NE(test::errorOf([&] { mapFromRecording(rec, {}, {}); }).find("expected a pose per frame"), std::string::npos);
}

// ---------------------------------------------------------------- parameters and start
TEST(LocalizeParameters, BuiltInDefaultsAreTheDocumentedOnes) {
  const nlohmann::json& documented = defaults().documented("localize");
  const nlohmann::json used = defaultParams().toJson();
  for (const auto& [key, value] : used.items()) {
    ASSERT_TRUE(documented.contains(key)) << key << " is used but not documented";
    EXPECT_EQ(value, documented[key]["value"]) << key;
  }
  for (const auto& [key, doc] : documented.items())
    EXPECT_TRUE(used.contains(key)) << key << " is documented, not used";
}

TEST(LocalizeParameters, BadValuesNameTheKey) {
  nlohmann::json params = defaults().values("localize");
  params["min_inlier_ratio"] = 1.5;
  EXPECT_NE(test::errorOf([&] { LocalizationParams::fromParameters(params); }).find("min_inlier_ratio"),
            std::string::npos);
  params = defaults().values("localize");
  params["min_range"] = 200.0;
  EXPECT_NE(test::errorOf([&] { LocalizationParams::fromParameters(params); }).find("min_range"), std::string::npos);
}

TEST(LocalizeStart, ParsesGroundTruthAndGuesses) {
  EXPECT_EQ(parseLocalizationStart("gt").kind, LocalizationStart::Kind::GroundTruth);
  EXPECT_EQ(parseLocalizationStart("global").kind, LocalizationStart::Kind::Global);
  const LocalizationStart guess = parseLocalizationStart("10,-2.5,1.8,90");
  EXPECT_EQ(guess.kind, LocalizationStart::Kind::Guess);
  EXPECT_TRUE(guess.guess.translation().isApprox(Eigen::Vector3d(10, -2.5, 1.8)));
  EXPECT_NEAR(rpyFromRotation(guess.guess.linear()).yaw, M_PI / 2, 1e-12);
  EXPECT_NE(test::errorOf([] { parseLocalizationStart("1,2,3"); }).find("four numbers"), std::string::npos);
  EXPECT_NE(test::errorOf([] { parseLocalizationStart("1,2,x,4"); }).find("'x' is not a number"), std::string::npos);
  EXPECT_NE(test::errorOf([] { parseLocalizationStart("1e10,0,0,0"); }).find("beyond 1e9"), std::string::npos);
}

// ---------------------------------------------------------------- real data
// The shared MulRan keyframes: the odd ones make the map, the even ones are localized
// in it from a start a metre and 5 degrees off.
TEST(LocalizeShared, MulranKeyframesInAMapOfTheOtherKeyframes) {
  LIDARLOC_REQUIRE_SHARED(data, "mulran-kaist03");
  const fs::path dir = test::scratchDir();
  const std::vector<std::string> poses = [&] {
    std::vector<std::string> lines;
    std::ifstream in(data / "poses.txt");
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  }();
  const std::vector<std::string> times = [&] {
    std::vector<std::string> lines;
    std::ifstream in(data / "times.txt");
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  }();
  ASSERT_EQ(poses.size(), 21u);
  for (const char* part : {"odd", "even"}) {
    fs::create_directories(dir / part / "scans");
    std::ofstream p(dir / part / "poses.txt"), t(dir / part / "times.txt");
    for (std::size_t i = std::string(part) == "odd" ? 1 : 0; i < poses.size(); i += 2) {
      char name[32];
      std::snprintf(name, sizeof name, "%06zu.pcd", i);
      fs::create_symlink(data / "scans" / name, dir / part / "scans" / name);
      p << poses[i] << "\n";
      t << times[i] << "\n";
    }
  }
  const Recording odd = Recording::open(dir / "odd"), even = Recording::open(dir / "even");
  std::vector<std::optional<Pose>> odd_poses;
  for (const FrameInfo& f : odd.frames()) odd_poses.push_back(f.ground_truth);
  const PriorMap map = mapFromRecording(odd, odd_poses, {});

  LocalizeOptions options;
  options.params = defaultParams();
  options.odometry_params = defaults().values("lidarloc");
  options.odometry_limits = PlausibilityLimits::fromParameters(defaults().values("plausibility"));
  options.start.kind = LocalizationStart::Kind::Guess;
  const Pose truth0 = *even.info(0).ground_truth;
  options.start.guess = truth0;
  options.start.guess.translation() += Eigen::Vector3d(0.8, -0.6, 0.0);
  options.start.guess.linear() = Eigen::AngleAxisd(5 * kRadiansPerDegree, Eigen::Vector3d::UnitZ()) * truth0.linear();
  const MethodRun run = localizeRecording(even, map, options);
  ASSERT_EQ(run.poses.size(), even.size());
  double sum = 0, worst = 0;
  for (std::size_t i = 0; i < even.size(); ++i) {
    EXPECT_FALSE(run.frames[i].flagged) << i << " " << run.frames[i].reason;
    const double e = (run.poses[i].translation() - even.info(i).ground_truth->translation()).norm();
    sum += e * e;
    worst = std::max(worst, e);
  }
  // The reference is SLAM-optimized, good to a few centimetres.
  EXPECT_LT(std::sqrt(sum / even.size()), 0.06);
  EXPECT_LT(worst, 0.15);
}

// ---------------------------------------------------------------- CLI
TEST(LocalizeCli, MapLocalizeAndEvaluateASimulatedDrive) {
  const fs::path dir = test::scratchDir();
  const std::string town = " --town " + kTinyTown;
  ASSERT_EQ(test::runCli("-q simulate" + town + " --seed 7 --frames 30 --lidar vlp16 --format binary --out " +
                             (dir / "drive").string(),
                         dir / "simulate"),
            0);
  ASSERT_EQ(test::runCli("-q map" + town + " --out " + (dir / "map").string(), dir / "map"), 0)
      << test::readText(dir / "map.err");
  EXPECT_NE(test::readText(dir / "map.out").find("points at 0.50 m"), std::string::npos);
  ASSERT_EQ(test::runCli("info " + (dir / "map").string(), dir / "info"), 0);
  EXPECT_NE(test::readText(dir / "info.out").find("world frame of the simulated town tiny"), std::string::npos);
  ASSERT_EQ(test::runCli("-q localize " + (dir / "drive").string() + " --map " + (dir / "map").string() + " --out " +
                             (dir / "results").string(),
                         dir / "localize"),
            0)
      << test::readText(dir / "localize.err");
  for (const char* file : {"poses_kitti.txt", "poses_tum.txt", "frames.csv", "run.json"})
    EXPECT_TRUE(fs::exists(dir / "results" / "localize" / file)) << file;
  EXPECT_NE(test::readText(dir / "localize.out").find(" 0 lost"), std::string::npos)
      << test::readText(dir / "localize.out");
  ASSERT_EQ(test::runCli("-q eval " + (dir / "results").string() + " --gt " + (dir / "drive").string() +
                             " --align none --out " + (dir / "eval").string(),
                         dir / "eval"),
            0)
      << test::readText(dir / "eval.err");
  const nlohmann::json metrics = readJsonFile(dir / "eval" / "metrics.json");
  const std::string text = metrics.dump();
  ASSERT_NE(text.find("localize"), std::string::npos);
  // run.json names the map, and render draws the localized path in it (figure 13).
  const nlohmann::json tracked = readJsonFile(dir / "results" / "localize" / "run.json");
  EXPECT_EQ(tracked["parameters"]["map"]["path"], fs::absolute(dir / "map").lexically_normal().string());
  ASSERT_EQ(test::runCli("-q render " + (dir / "results").string() + " --gt " + (dir / "drive").string() +
                             " --align none --out " + (dir / "figures").string(),
                         dir / "render"),
            0)
      << test::readText(dir / "render.err");
  EXPECT_GT(fs::file_size(dir / "figures" / "13_prior_map_localize.png"), 10000u);
  // The same without any prior: a global start.
  ASSERT_EQ(test::runCli("-q localize " + (dir / "drive").string() + " --map " + (dir / "map").string() +
                             " --init global --max-frames 3 --out " + (dir / "global").string(),
                         dir / "global"),
            0)
      << test::readText(dir / "global.err");
  const nlohmann::json run = readJsonFile(dir / "global" / "localize" / "run.json");
  EXPECT_EQ(run["parameters"]["start"]["kind"], "global");
  EXPECT_GT(run["parameters"]["start"]["places"].get<int>(), 100);
  const std::string global_first = test::readText(dir / "global" / "localize" / "poses_kitti.txt");
  const std::string gt_first = test::readText(dir / "results" / "localize" / "poses_kitti.txt");
  const auto position = [](const std::string& kitti) {
    std::istringstream in(kitti.substr(0, kitti.find('\n')));
    std::vector<double> v(12);
    for (double& x : v) in >> x;
    return Eigen::Vector3d(v[3], v[7], v[11]);
  };
  EXPECT_LT((position(global_first) - position(gt_first)).norm(), 0.1);
  // A map of the drive itself (its ground truth) localizes it as well.
  ASSERT_EQ(test::runCli("-q map " + (dir / "drive").string() + " --out " + (dir / "drive-map").string(), dir / "map2"),
            0)
      << test::readText(dir / "map2.err");
  EXPECT_NE(test::readText(dir / "map2.out").find("removed as moving objects"), std::string::npos);
}

TEST(LocalizeCli, BadStartsAndForeignOutputsAreRefused) {
  const fs::path dir = test::scratchDir();
  ASSERT_EQ(test::runCli("-q simulate --town " + kTinyTown + " --frames 3 --lidar vlp16 --format binary --out " +
                             (dir / "drive").string(),
                         dir / "simulate"),
            0);
  ASSERT_EQ(test::runCli("-q map " + (dir / "drive").string() + " --out " + (dir / "map").string(), dir / "map"), 0);
  const std::string localize = "-q localize " + (dir / "drive").string() + " --map " + (dir / "map").string();
  EXPECT_EQ(test::runCli(localize + " --out " + (dir / "r").string() + " --init 1,2", dir / "bad"), 1);
  EXPECT_NE(test::readText(dir / "bad.err").find("--init 1,2: expected gt, global or four numbers"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "r"));
  fs::create_directories(dir / "mine" / "localize");
  std::ofstream(dir / "mine" / "localize" / "notes.txt") << "mine";
  EXPECT_EQ(test::runCli(localize + " --out " + (dir / "mine").string(), dir / "foreign"), 1);
  EXPECT_EQ(test::readText(dir / "mine" / "localize" / "notes.txt"), "mine");
  EXPECT_EQ(test::runCli("-q map --out " + (dir / "m2").string(), dir / "neither"), 1);
  EXPECT_NE(test::readText(dir / "neither.err").find("give either a RECORDING or --town"), std::string::npos);
  EXPECT_EQ(test::runCli("-q localize " + (dir / "drive").string() + " --map " + (dir / "drive").string() + " --out " +
                             (dir / "r").string(),
                         dir / "notmap"),
            1);
  EXPECT_NE(test::readText(dir / "notmap.err").find("not a map folder"), std::string::npos);
}
