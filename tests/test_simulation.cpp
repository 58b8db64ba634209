#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "pipeline/common/error.h"
#include "pipeline/geometry/carla.h"
#include "pipeline/recording/recording.h"
#include "pipeline/simulation/raycaster.h"
#include "pipeline/simulation/simulation.h"
#include "tests/mesh_distance.h"
#include "tests/test_support.h"

using namespace lidarloc;
using namespace lidarloc::sim;
namespace fs = std::filesystem;

namespace {

const std::string kTinyTown = std::string(LIDARLOC_TEST_DATA_DIR) + "/towns/tiny.json";

// A small, quick sensor: 16 lasers, 300 columns a sweep.
SimulationConfig quickConfig() {
  SimulationConfig c;
  c.town = kTinyTown;
  c.frames = 4;
  c.lidar = lidarPreset("vlp16");
  c.lidar.points_per_second = 16 * 300 * 10;
  c.lidar.range = 60;
  return c;
}

std::shared_ptr<const Town> tinyTown() {
  static const auto town = std::make_shared<const Town>(loadTown(kTinyTown));
  return town;
}

// Exact planes and solid vegetation, for tests of exact geometry.
std::shared_ptr<const Town> idealTinyTown() {
  static const auto town = std::make_shared<const Town>(loadTown(kTinyTown, std::nullopt, true));
  return town;
}

std::map<std::string, std::string> filesUnder(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = test::readText(e.path());
  return files;
}

}  // namespace

TEST(SimulationTown, ShippedTownsGenerateDeterministically) {
  for (const char* name : {"downtown", "suburb"}) {
    const Town a = loadTown(name), b = loadTown(name);
    ASSERT_GT(a.mesh().triangleCount(), 100000u) << name;
    EXPECT_EQ(a.mesh().vertices, b.mesh().vertices) << name;
    EXPECT_EQ(a.mesh().triangles, b.mesh().triangles) << name;
    const auto histogram = a.mesh().surfaceHistogram();
    for (Surface s :
         {Surface::Road, Surface::LaneMarking, Surface::Sidewalk, Surface::Curb, Surface::BuildingWall, Surface::Roof,
          Surface::Pole, Surface::TreeCrown, Surface::ParkedCar, Surface::Sign, Surface::StreetFurniture})
      EXPECT_GT(histogram[static_cast<int>(s)], 0u) << name << " has no " << surfaceName(s);
    EXPECT_EQ(histogram[static_cast<int>(Surface::TrafficCar)], 0u) << "traffic is not part of the static world";
    ASSERT_FALSE(a.hills().empty());
  }
  EXPECT_GT(loadTown("suburb").mesh().surfaceHistogram()[static_cast<int>(Surface::Hedge)], 0u);
  EXPECT_GT(loadTown("downtown").mesh().surfaceHistogram()[static_cast<int>(Surface::Balcony)], 0u);
  EXPECT_EQ(loadTown("downtown", std::nullopt, true).mesh().surfaceHistogram()[static_cast<int>(Surface::Balcony)], 0u)
      << "the ideal town has flat facades";
  EXPECT_NE(loadTown("downtown", 99).mesh().vertices, loadTown("downtown").mesh().vertices);
}

TEST(SimulationTown, ErrorsNameTheFileAndKey) {
  const fs::path dir = test::scratchDir();
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  };
  const std::string syntax = write("syntax.json", "{\n  \"grid\": {\n    \"columns\": 3,,\n  }\n}\n");
  std::string e = test::errorOf([&] { loadTown(syntax); });
  EXPECT_NE(e.find("syntax.json:3"), std::string::npos) << e;
  e = test::errorOf([&] { loadTown(write("typo.json", R"({"grid": {"colums": 3}})")); });
  EXPECT_NE(e.find("typo.json"), std::string::npos) << e;
  EXPECT_NE(e.find("grid.colums: unknown key"), std::string::npos) << e;
  e = test::errorOf([&] { loadTown(write("range.json", R"({"roads": {"lane_width": 9}})")); });
  EXPECT_NE(e.find("roads.lane_width: 9 is outside [2.5, 5]"), std::string::npos) << e;
  e = test::errorOf([&] { loadTown(write("type.json", R"({"hills": [{"centre": "middle"}]})")); });
  EXPECT_NE(e.find("hills[0].centre: expected [x, y]"), std::string::npos) << e;
  e = test::errorOf([&] { loadTown("atlantis"); });
  EXPECT_NE(e.find("unknown town 'atlantis'"), std::string::npos) << e;
  EXPECT_NE(e.find("downtown"), std::string::npos) << e;
  e = test::errorOf([&] { loadTown((dir / "missing.json").string()); });
  EXPECT_NE(e.find("missing.json: town scene file not found"), std::string::npos) << e;
}

TEST(SimulationRayCaster, PacketsAgreeAndMovingObjectsInterpolate) {
  TriangleMesh world;
  MeshBuilder(world).box({10.5, 0}, {0.5, 20}, 0, -1, 5, {Surface::BuildingWall, 0.4f, {}});
  TriangleMesh car;
  MeshBuilder(car).box({5, -5}, {1, 1}, 0, -1, 1, {Surface::TrafficCar, 0.7f, {}});
  std::vector<Eigen::Vector3f> car_end = car.vertices;
  for (auto& v : car_end) v.y() += 10;  // the car crosses y = 0 at mid-interval
  const RayCaster caster(world);
  const auto moving = caster.moving(car, car_end);
  std::vector<Ray> rays;
  for (int k = 0; k < 37; ++k) {
    Ray r;
    r.origin = Eigen::Vector3f(0, 0, 0.5f);
    const float a = 0.02f * (k - 18);
    r.direction = Eigen::Vector3f(std::cos(a), std::sin(a), 0);
    r.max_distance = 50;
    r.time = static_cast<float>(k % 3) / 2;  // 0, 0.5, 1
    r.active = k != 7;
    rays.push_back(r);
  }
  std::vector<std::vector<Hit>> by_width;
  for (int width : {1, 4, 8, 16}) {
    by_width.emplace_back(rays.size());
    caster.intersect(rays.data(), by_width.back().data(), rays.size(), moving.get(), width);
  }
  for (std::size_t w = 1; w < by_width.size(); ++w)
    for (std::size_t k = 0; k < rays.size(); ++k) {
      EXPECT_EQ(by_width[w][k].distance, by_width[0][k].distance) << k;
      EXPECT_EQ(by_width[w][k].surface, by_width[0][k].surface) << k;
    }
  const std::vector<Hit>& hits = by_width[0];
  EXPECT_FALSE(hits[7].valid()) << "inactive rays are not cast";
  const Hit& straight_mid = hits[19];  // time 0.5, nearly straight ahead
  EXPECT_EQ(straight_mid.surface, Surface::TrafficCar);
  EXPECT_NEAR(straight_mid.distance, 4.0, 0.01);
  EXPECT_NEAR(straight_mid.reflectivity, 0.7f, 1e-6);
  const Hit& straight_start = hits[18];  // time 0: the car is still at y = -5
  EXPECT_EQ(straight_start.surface, Surface::BuildingWall);
  EXPECT_NEAR(straight_start.distance, 10.0, 1e-4);
  EXPECT_NEAR(straight_start.cos_incidence, 1.0, 1e-6);
  EXPECT_THROW(caster.intersect(rays.data(), by_width[0].data(), rays.size(), nullptr, 3), Error);
}

TEST(SimulationLidar, PresetsParse) {
  for (const std::string& name : lidarPresetNames()) {
    const LidarConfig c = lidarPreset(name);
    EXPECT_NO_THROW(validate(c)) << name;
    EXPECT_EQ(c.preset, name);
    EXPECT_GT(c.raysPerFrame(), 1000u) << name;
  }
  const LidarConfig thesis = lidarPreset("thesis");
  EXPECT_EQ(thesis.channels, 360);
  EXPECT_EQ(thesis.range, 30);
  EXPECT_EQ(thesis.points_per_second, 1.3e6);
  EXPECT_EQ(thesis.rotation_frequency, 20);
  EXPECT_EQ(thesis.upper_fov, 45);
  EXPECT_EQ(thesis.lower_fov, -60);
  EXPECT_EQ(thesis.mount.z, 4.0);
  EXPECT_EQ(thesis.raysPerChannel(), 181);  // 1.3e6 / 20 / 360 = 180.6, rounded as CARLA does
  const LidarConfig carla = lidarPreset("carla-default");
  EXPECT_EQ(carla.channels, 32);
  EXPECT_EQ(carla.range, 10);
  EXPECT_EQ(carla.points_per_second, 56000);
  EXPECT_EQ(carla.dropoff_general_rate, 0.45);
  EXPECT_EQ(carla.intensity_model, IntensityModel::Carla);
  const std::vector<double> e = thesis.channelElevations();
  EXPECT_DOUBLE_EQ(e.front(), 45);
  EXPECT_DOUBLE_EQ(e.back(), -60);
  EXPECT_NE(test::errorOf([] { lidarPreset("hdl32"); }).find("known: carla-default, thesis"), std::string::npos);
}

// The real sensors' beam layouts: the HDL-64E's two blocks, the OS1-64's two fields of
// view; the ideal twin spaces the same beams evenly.
TEST(SimulationLidar, RealBeamLayouts) {
  const std::vector<double> hdl = lidarPreset("hdl64").channelElevations();
  ASSERT_EQ(hdl.size(), 64u);
  EXPECT_DOUBLE_EQ(hdl.front(), 2.0);
  EXPECT_DOUBLE_EQ(hdl[31], -8.33);
  EXPECT_DOUBLE_EQ(hdl[32], -8.83);
  EXPECT_DOUBLE_EQ(hdl.back(), -24.8);
  EXPECT_NEAR(hdl[0] - hdl[1], 1.0 / 3, 1e-3) << "upper block: 1/3 degree";
  EXPECT_NEAR(hdl[32] - hdl[33], 0.515, 1e-3) << "lower block: about 1/2 degree";
  const std::vector<double> even = idealSensor(lidarPreset("hdl64")).channelElevations();
  EXPECT_NEAR(even[0] - even[1], 26.8 / 63, 1e-9);
  EXPECT_DOUBLE_EQ(lidarPreset("os1-64").channelElevations().front(), 22.5);
  EXPECT_DOUBLE_EQ(lidarPreset("os1-64-gen1").channelElevations().front(), 16.6);
  EXPECT_DOUBLE_EQ(lidarPreset("os1-64-gen1").channelElevations().back(), -16.6);
  const std::vector<double> vlp = lidarPreset("vlp16").channelElevations();
  EXPECT_NEAR(vlp[0] - vlp[1], 2.0, 1e-9);
}

// The rosette's pattern itself: within the ellipse, its rays twice as dense at the centre
// as at the rim (every petal passes the centre), and no laser back where it was one frame
// earlier.
TEST(SimulationLidar, RosettePatternIsDensestAtItsCentre) {
  const LidarConfig lidar = lidarPreset("livox-avia");
  const double half_width = 0.5 * lidar.horizontal_fov, half_height = 0.5 * (lidar.upper_fov - lidar.lower_fov);
  const int samples = 100000;
  std::size_t centre = 0, rim = 0;
  double nearest_repeat = 1e9;
  for (int k = 0; k < samples; ++k) {
    const double t = 1.0 * k / samples;
    for (int laser = 0; laser < lidar.channels; ++laser) {
      const std::pair<double, double> d = lidar.rosetteDirection(laser, t);
      const double radius = std::hypot(d.first / half_width, d.second / half_height);
      ASSERT_LE(radius, 1 + 1e-9);
      centre += radius < 0.3;
      rim += radius > 0.7;
      const std::pair<double, double> later = lidar.rosetteDirection(laser, t + lidar.framePeriod());
      nearest_repeat = std::min(nearest_repeat, std::hypot(later.first - d.first, later.second - d.second));
    }
  }
  // Shares of the ellipse's area: 0.09 within 0.3 of the centre, 0.51 beyond 0.7.
  EXPECT_GT(centre / 0.09, 2.0 * rim / 0.51);
  EXPECT_GT(nearest_repeat, 0.01) << "degrees: a frame later every laser points elsewhere";
}

// One sensor instance keeps one calibration; another seed is another sensor.
TEST(SimulationLidar, CalibrationErrorIsFixedPerSensor) {
  LidarConfig c = lidarPreset("hdl64");
  const auto a = laserCalibrationErrors(c), b = laserCalibrationErrors(c);
  c.calibration_seed = 2;
  const auto other = laserCalibrationErrors(c);
  ASSERT_EQ(a.size(), 64u);
  double elevation = 0, range = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].elevation, b[i].elevation);
    EXPECT_EQ(a[i].range, b[i].range);
    EXPECT_NE(a[i].elevation, other[i].elevation);
    elevation += a[i].elevation * a[i].elevation;
    range += a[i].range * a[i].range;
  }
  // 64 draws: the sample RMS is within 30 % of the standard deviation.
  EXPECT_NEAR(std::sqrt(elevation / 64), 0.06, 0.018);
  EXPECT_NEAR(std::sqrt(range / 64), 0.015, 0.0045);
  for (const auto& e : laserCalibrationErrors(idealSensor(c))) EXPECT_EQ(e.elevation + e.azimuth + e.range, 0.0);
}

TEST(SimulationLidar, BadParametersAreExplained) {
  auto failure = [](auto change) {
    LidarConfig c = lidarPreset("hdl64");
    change(c);
    return test::errorOf([&] { validate(c); });
  };
  EXPECT_NE(failure([](LidarConfig& c) { c.range = -1; }).find("range = -1 is invalid"), std::string::npos);
  EXPECT_NE(failure([](LidarConfig& c) { c.lower_fov = 5; }).find("lower_fov"), std::string::npos);
  EXPECT_NE(failure([](LidarConfig& c) { c.dropoff_general_rate = 1.5; }).find("dropoff_general_rate"),
            std::string::npos);
  EXPECT_NE(failure([](LidarConfig& c) { c.points_per_second = 10; }).find("less than one ray"), std::string::npos);
  EXPECT_NE(failure([](LidarConfig& c) { c.rosette_prism_rate = 100; }).find("rosette_counter_rate"),
            std::string::npos);
  EXPECT_NE(failure([](LidarConfig& c) { c.rosette_prism_rate = c.rosette_counter_rate = 100; }).find("one line"),
            std::string::npos);
  EXPECT_NE(
      failure([](LidarConfig& c) { c.rosette_prism_rate = 100, c.rosette_counter_rate = 160; }).find("horizontal_fov"),
      std::string::npos)
      << "a rosette cannot look all around";
  LidarConfig c;
  const auto& channels = lidarParameters().front();
  ASSERT_STREQ(channels.name, "channels");
  EXPECT_NE(test::errorOf([&] { channels.set(c, 2.5); }).find("whole number"), std::string::npos);
}

TEST(SimulationCli, BadOptionsFailCleanly) {
  const fs::path dir = test::scratchDir();
  const std::string out = (dir / "rec").string();
  const std::string any_town = "simulate --out " + out + " --frames 2 ";
  const std::string base = any_town + "--town " + kTinyTown + " ";
  EXPECT_NE(test::runCli(base + "--lidar nope", dir / "preset"), 0);
  EXPECT_NE(test::readText(dir / "preset.err").find("unknown LIDAR preset 'nope'"), std::string::npos);
  EXPECT_NE(test::runCli(base + "--channels 0", dir / "channels"), 0);
  EXPECT_NE(test::readText(dir / "channels.err").find("channels"), std::string::npos);
  EXPECT_NE(test::runCli(base + "--format xyz", dir / "format"), 0);
  EXPECT_NE(test::runCli(base + "--route loop --loop-blocks 3 1", dir / "loop"), 0);
  EXPECT_NE(test::readText(dir / "loop.err").find("a loop of 3 x 1 blocks does not fit"), std::string::npos);
  EXPECT_NE(test::runCli("simulate --frames 2", dir / "noout"), 0);
  EXPECT_NE(test::readText(dir / "noout.err").find("--out"), std::string::npos);
  EXPECT_NE(test::runCli(any_town + "--town " + (dir / "none.json").string(), dir / "town"), 0);
  EXPECT_NE(test::readText(dir / "town.err").find("none.json"), std::string::npos);
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().rfind("rec", 0), std::string::npos) << "left behind: " << e.path();
}

TEST(SimulationCli, WritesARecordingThatInfoReads) {
  const fs::path dir = test::scratchDir();
  const std::string out = (dir / "rec").string();
  ASSERT_EQ(test::runCli("simulate --out " + out + " --town " + kTinyTown +
                             " --frames 3 --lidar vlp16 --points_per_second 48000 --noise-stddev 0 --format binary",
                         dir / "sim"),
            0)
      << test::readText(dir / "sim.err");
  ASSERT_EQ(test::runCli("info " + out, dir / "info"), 0);
  EXPECT_NE(test::readText(dir / "info.out").find("frames:       3"), std::string::npos);
  const std::string json = test::readText(fs::path(out) / "recording.json");
  EXPECT_NE(json.find("\"noise_stddev\": 0.0"), std::string::npos);
  EXPECT_NE(json.find("\"points_per_second\": 48000.0"), std::string::npos);
  EXPECT_NE(json.find("\"lidarloc_version\""), std::string::npos);
}

// recording.json names the town it was made in, so that figures can build it again.
TEST(SimulationRecording, RecordingJsonNamesItsTown) {
  const fs::path dir = test::scratchDir();
  SimulationConfig config = quickConfig();
  config.frames = 2;
  simulate(config, dir / "rec", {"simulate"});
  const std::optional<RecordedTown> town = readRecordedTown(dir / "rec");
  ASSERT_TRUE(town);
  EXPECT_EQ(town->name, tinyTown()->name());
  EXPECT_EQ(town->layout_seed, tinyTown()->layoutSeed());
  EXPECT_EQ(town->source_hash, townSourceHash(*tinyTown()));
  // A scene file of the user's own (not a built-in town) is found again by its path.
  EXPECT_EQ(fs::path(town->town), fs::absolute(tinyTown()->sourceFile()).lexically_normal());
  EXPECT_FALSE(readRecordedTown(dir));  // no recording.json
  std::ofstream(dir / "recording.json") << R"({"town": {"layout_seed": 3}})";
  EXPECT_THROW(readRecordedTown(dir), InputError);
}

// The recording read back through the CARLA reader reproduces the simulator's own
// sensor poses and points.
TEST(SimulationRecording, RoundTripThroughCarlaReader) {
  const fs::path dir = test::scratchDir() / "rec";
  SimulationConfig config = quickConfig();
  config.frames = 30;                                     // 3 s: the ego gets moving
  config.lidar.mount = {0.4, -0.2, 1.9, 1.0, -2.0, 3.0};  // a mount with rotation exercises the conventions
  const SimulationSummary summary = simulate(config, dir, {"simulate"});
  EXPECT_EQ(summary.frames, 30u);
  EXPECT_FALSE(fs::exists(dir.string() + ".partial-" + std::to_string(::getpid())));
  const Simulation sim(tinyTown(), config);

  const Recording rec = Recording::open(dir);
  ASSERT_EQ(rec.layout(), Layout::Carla);
  ASSERT_EQ(rec.size(), 30u);
  ASSERT_TRUE(rec.hasGroundTruth());
  EXPECT_TRUE(rec.nativeFrameLeftHanded());
  double driven = 0;
  for (std::size_t k = 0; k < rec.size(); ++k) {
    const FrameInfo& f = rec.info(k);
    EXPECT_EQ(f.id, static_cast<std::int64_t>(k));
    EXPECT_NEAR(f.timestamp, sim.frameTimestamp(k), 1e-9);
    const Pose truth = sim.sensorPose(sim.frameTimestamp(k));
    EXPECT_LT((f.ground_truth->translation() - truth.translation()).norm(), 1e-5) << "frame " << k;
    EXPECT_LT(rotationAngle(f.ground_truth->linear().transpose() * truth.linear()), 1e-6) << "frame " << k;
    if (k > 0) driven += (truth.translation() - sim.sensorPose(sim.frameTimestamp(k - 1)).translation()).norm();
  }
  EXPECT_GT(driven, 2.0);
  // ASCII PLY keeps floats exactly (shortest round-trip), mirrored into CARLA's frame and back.
  for (std::size_t k : {0u, 29u}) {
    const Frame frame = rec.load(k);
    const PointCloud expected = sim.scan(k);
    ASSERT_EQ(frame.cloud.size(), expected.size());
    ASSERT_TRUE(frame.cloud.hasTime());
    EXPECT_EQ(frame.cloud.points, expected.points);
    EXPECT_EQ(frame.cloud.intensity, expected.intensity);
    EXPECT_EQ(frame.cloud.time, expected.time);
  }
}

// Every point lies on the town's surface, once put back into the world with the
// sensor pose of its own time; the pose at the frame timestamp would not do.
TEST(SimulationScan, PointsLieOnTheTownGeometry) {
  SimulationConfig config = quickConfig();
  config.frames = 60;
  config.traffic_cars = 0;
  config.lidar.noise_stddev = 0;
  config.ideal = true;
  const Simulation sim(idealTinyTown(), config);
  std::size_t frame = 0;
  for (std::size_t k = 0; k < sim.frameCount(); ++k)
    if (sim.egoSpeed(sim.frameTimestamp(k)) > sim.egoSpeed(sim.frameTimestamp(frame))) frame = k;
  ASSERT_GT(sim.egoSpeed(sim.frameTimestamp(frame)), 4.0) << "the ego should be driving";
  const PointCloud cloud = sim.scan(frame);
  ASSERT_GT(cloud.size(), 3000u);
  const double stamp = sim.frameTimestamp(frame), period = config.lidar.stepSeconds();
  const test::SurfaceDistance distance(sim.town().mesh());
  double worst = 0, worst_at_stamp = 0;
  std::size_t above_ground = 0;
  for (std::size_t i = 0; i < cloud.size(); i += 7) {
    ASSERT_GE(cloud.time[i], -period - 1e-6);
    ASSERT_LT(cloud.time[i], 0.0f);
    const Eigen::Vector3d p = cloud.points[i].cast<double>();
    ASSERT_LE(p.norm(), config.lidar.range + 1e-3);
    const Eigen::Vector3d world = sim.sensorPose(stamp + cloud.time[i]) * p;
    worst = std::max(worst, distance(world));
    worst_at_stamp = std::max(worst_at_stamp, distance(sim.sensorPose(stamp) * p));
    above_ground += world.z() > sim.town().groundHeight(world.x(), world.y()) + 1.0;
  }
  EXPECT_LT(worst, 0.005);
  EXPECT_GT(worst_at_stamp, 0.1) << "the vehicle moves during the sweep";
  EXPECT_GT(above_ground, 50u) << "walls, poles, trees and cars are seen, not just the ground";
}

// Lasers fire from above the sensor's origin and their points are reported in its frame:
// each point lies on the town, seen from its emitter at its laser's elevation.
TEST(SimulationScan, LasersFireFromTheirEmittersAboveTheOrigin) {
  SimulationConfig config = quickConfig();
  config.traffic_cars = 0;
  config.sweep_motion = false;
  LidarConfig& lidar = config.lidar;
  lidar.noise_stddev = lidar.beam_divergence = lidar.mixed_pixel_max_gap = lidar.detection_range = 0;
  lidar.calibration_elevation_stddev = lidar.calibration_azimuth_stddev = lidar.calibration_range_stddev = 0;
  lidar.emitter_height = 0.3;
  const Simulation sim(idealTinyTown(), config);
  const PointCloud cloud = sim.scan(2);
  ASSERT_GT(cloud.size(), 3000u);
  const test::SurfaceDistance distance(sim.town().mesh());
  const std::vector<double> elevations = lidar.channelElevations();
  const Eigen::Vector3d emitter(0, 0, lidar.emitter_height);
  double worst_surface = 0, worst_elevation = 0, largest_shift = 0;
  for (std::size_t i = 0; i < cloud.size(); i += 5) {
    const Eigen::Vector3d p = cloud.points[i].cast<double>();
    worst_surface = std::max(worst_surface, distance(sim.sensorPose(sim.frameTimestamp(2)) * p));
    const Eigen::Vector3d ray = p - emitter;
    const double seen = std::asin(ray.z() / ray.norm()) * 180 / M_PI;
    double nearest = 180;
    for (double e : elevations) nearest = std::min(nearest, std::abs(seen - e));
    worst_elevation = std::max(worst_elevation, nearest);
    largest_shift = std::max(largest_shift, std::abs(std::asin(p.z() / p.norm()) * 180 / M_PI - seen));
  }
  EXPECT_LT(worst_surface, 0.005);
  EXPECT_LT(worst_elevation, 0.01);
  EXPECT_GT(largest_shift, 1.0) << "seen from the origin, near points are off their laser's elevation";
}

// The Livox-like rosette's scan: every point within its elliptic field, per-point times
// across the frame, and a pattern that does not repeat: the next frame hits directions the
// first missed.
TEST(SimulationScan, RosetteFillsItsFieldWithoutRepeating) {
  SimulationConfig config = quickConfig();
  config.traffic_cars = 0;
  config.lidar = lidarPreset("livox-avia");
  ASSERT_TRUE(config.lidar.rosette());
  const Simulation sim(tinyTown(), config);
  const LidarConfig& lidar = config.lidar;
  auto cellsOf = [&](const PointCloud& cloud) {
    std::set<std::pair<int, int>> cells;  // 0.5 degree cells of (azimuth, elevation)
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3d p = cloud.points[i].cast<double>();
      const double azimuth = std::atan2(p.y(), p.x()) * 180 / M_PI,
                   elevation = std::asin(p.z() / p.norm()) * 180 / M_PI;
      EXPECT_LE(
          std::hypot(azimuth / (0.5 * lidar.horizontal_fov), elevation / (0.5 * (lidar.upper_fov - lidar.lower_fov))),
          1.01)
          << "point " << i << " outside the field";
      cells.insert({static_cast<int>(std::floor(azimuth / 0.5)), static_cast<int>(std::floor(elevation / 0.5))});
    }
    return cells;
  };
  const PointCloud first = sim.scan(1), second = sim.scan(2);
  ASSERT_GT(first.size(), 5000u);
  ASSERT_EQ(first.time.size(), first.size());
  EXPECT_LT(*std::min_element(first.time.begin(), first.time.end()), -0.09f);
  EXPECT_GT(*std::max_element(first.time.begin(), first.time.end()), -0.01f);
  const auto seen = cellsOf(first);
  std::size_t new_cells = 0;
  for (const auto& cell : cellsOf(second)) new_cells += !seen.count(cell);
  EXPECT_GT(new_cells, seen.size() / 5) << "the next frame fills gaps of the first";
}

// CARLA's way: the whole frame from the pose at its timestamp, no per-point times.
TEST(SimulationScan, WithoutSweepMotionTheFramePoseFits) {
  SimulationConfig config = quickConfig();
  config.frames = 40;
  config.traffic_cars = 0;
  config.lidar.noise_stddev = 0;
  config.sweep_motion = false;
  config.ideal = true;
  const Simulation sim(idealTinyTown(), config);
  const std::size_t frame = 39;
  ASSERT_GT(sim.egoSpeed(sim.frameTimestamp(frame)), 2.0);
  const PointCloud cloud = sim.scan(frame);
  ASSERT_FALSE(cloud.hasTime());
  const test::SurfaceDistance distance(sim.town().mesh());
  const Pose pose = sim.sensorPose(sim.frameTimestamp(frame));
  double worst = 0;
  for (std::size_t i = 0; i < cloud.size(); i += 11)
    worst = std::max(worst, distance(pose * cloud.points[i].cast<double>()));
  EXPECT_LT(worst, 0.005);
}

// The real world is not the ideal one: points inside crowns and hedges, rough ground,
// saturated retroreflectors; and each model switches off on its own.
TEST(SimulationScan, RealWorldModelsAndTheirSwitches) {
  const fs::path dir = test::scratchDir();
  const std::string tiny = test::readText(kTinyTown);
  // The tiny town with keys added to two of its sections.
  auto townWith = [&](const std::string& name, const std::string& vegetation, const std::string& furniture) {
    std::string text = tiny;
    for (const auto& [section, keys] : {std::pair<std::string, std::string>{R"("vegetation": {)", vegetation},
                                        {R"("street_furniture": {)", furniture}})
      text.replace(text.find(section), section.size(), section + keys);
    const fs::path file = dir / (name + ".json");
    std::ofstream(file) << text;
    return std::make_shared<const Town>(loadTown(file.string()));
  };
  SimulationConfig config = quickConfig();
  config.frames = 40;
  config.traffic_cars = 0;
  config.lidar = lidarPreset("hdl64");
  config.lidar.points_per_second = 64 * 500 * 10;
  const test::SurfaceDistance distance(idealTinyTown()->mesh());
  struct Seen {
    std::size_t points = 0, inside = 0, saturated = 0;
    double near_rms = 0;
  };
  auto look = [&](std::shared_ptr<const Town> town, bool ideal) {
    SimulationConfig c = config;
    c.ideal = ideal;
    const Simulation sim(std::move(town), c);
    const std::size_t frame = 39;
    const PointCloud cloud = sim.scan(frame);
    Seen seen;
    std::size_t near = 0;
    for (std::size_t i = 0; i < cloud.size(); i += 3) {
      const Eigen::Vector3d world =
          sim.sensorPose(sim.frameTimestamp(frame) + cloud.time[i]) * cloud.points[i].cast<double>();
      const double d = distance(world);
      ++seen.points;
      seen.inside += d > 0.3;
      if (d < 0.1) seen.near_rms += d * d, ++near;
      seen.saturated += cloud.intensity[i] >= 0.999f;
    }
    seen.near_rms = std::sqrt(seen.near_rms / near);
    return seen;
  };
  const Seen ideal = look(idealTinyTown(), true), real = look(tinyTown(), false);
  // Without clutter (new triangles) and mixed pixels (points between surfaces), what
  // lies inside something is in the crowns and hedges.
  config.lidar.mixed_pixel_max_gap = 0;
  const std::string no_clutter = R"("clutter_spacing": 0, "fence_rate": 0, )";
  const Seen volumes = look(townWith("volumes", "", no_clutter), false);
  const Seen solid = look(townWith("solid", R"("crown_extinction": 0, "hedge_extinction": 0, )", no_clutter), false);
  // The ideal world's points lie on its triangles (traffic is off): none inside anything.
  EXPECT_LT(ideal.inside, ideal.points / 1000 + 1);
  EXPECT_EQ(ideal.saturated, 0u);
  EXPECT_GT(real.inside, ideal.inside + 50);
  EXPECT_GT(volumes.inside, 3 * solid.inside + 20) << volumes.inside << " vs " << solid.inside;
  // Noise, calibration, relief and grass: the real ground is rougher.
  EXPECT_GT(real.near_rms, 1.3 * ideal.near_rms) << real.near_rms << " vs " << ideal.near_rms;
  EXPECT_GT(real.saturated, 0u) << "signs and plates saturate the intensity";
}

TEST(SimulationTown, FacadeReliefAndLanePaint) {
  const Town town = loadTown("downtown"), ideal = loadTown("downtown", std::nullopt, true);
  const SurfaceModels& m = town.surfaceModels();
  ASSERT_GT(m.ledge_depth, 0);
  ASSERT_GT(m.door_recess, 0);
  // A facade facing east at x = 0 (its bays run along y): the middle of each bay of the
  // ground storey (a window or a door, or neither), and the string course above it.
  const Eigen::Vector3d east(1, 0, 0);
  std::size_t windows = 0, doors = 0, ledges = 0, bays = 0;
  for (int bay = 0; bay < 200; ++bay, ++bays) {
    const double y = 2.6 * bay + 1.3, floor = town.groundHeight(0, y) + town.curbHeight();
    const SurfaceDetail middle = town.surfaceDetail(Surface::BuildingWall, {0, y, floor + 1.5}, east, 0.4f);
    windows += middle.offset == -m.window_recess && middle.reflectivity == static_cast<float>(m.window_reflectivity);
    doors += middle.offset == -m.door_recess && middle.reflectivity < 0.4f;
    ledges += town.surfaceDetail(Surface::BuildingWall, {0, y, floor + 3.3}, east, 0.4f).offset == m.ledge_depth;
    const SurfaceDetail flat = ideal.surfaceDetail(Surface::BuildingWall, {0, y, floor + 1.5}, east, 0.4f);
    EXPECT_EQ(flat.offset, 0);
    EXPECT_EQ(flat.reflectivity, 0.4f);
  }
  EXPECT_GT(windows, bays / 2);
  EXPECT_GT(doors, bays / 20);
  EXPECT_LT(doors, bays / 4);
  EXPECT_EQ(ledges, bays);
  // Glass beads: lane paint is a weak retroreflector in the real world only.
  EXPECT_EQ(town.surfaceDetail(Surface::LaneMarking, {0, 0, 0}, {0, 0, 1}, 0.75f).reflectivity,
            static_cast<float>(m.lane_paint_reflectivity));
  EXPECT_GT(m.lane_paint_reflectivity, 1);
  EXPECT_EQ(ideal.surfaceDetail(Surface::LaneMarking, {0, 0, 0}, {0, 0, 1}, 0.75f).reflectivity, 0.75f);
}

TEST(SimulationScan, OwnBodyHidesTheBonnetAndBoot) {
  SimulationConfig config = quickConfig();
  config.traffic_cars = 0;
  config.lidar = lidarPreset("hdl64");
  config.lidar.points_per_second = 64 * 720 * 10;
  ASSERT_GT(config.lidar.vehicle_body_length, 0);
  // Points of the lowest lasers ahead, behind and to the sides: those fired below -22
  // degrees from the lower block's emitter 1.84 m up, which meet the 0.9 m high bonnet
  // and boot within 1.9 to 2.4 m of it.
  const Eigen::Vector3f emitter(0, 0, static_cast<float>(config.lidar.lower_block_emitter_height));
  ASSERT_GT(emitter.z(), 0);
  auto count = [&](const LidarConfig& lidar) {
    SimulationConfig c = config;
    c.lidar = lidar;
    const PointCloud cloud = Simulation(tinyTown(), c).scan(2);
    std::map<std::string, std::size_t> seen;
    for (const Eigen::Vector3f& p : cloud.points) {
      const Eigen::Vector3f ray = p - emitter;
      if (std::asin(ray.z() / ray.norm()) > -22 * M_PI / 180) continue;
      const double azimuth = std::atan2(p.y(), p.x()) * 180 / M_PI;
      if (std::abs(azimuth) < 5) ++seen["ahead"];
      if (std::abs(azimuth) > 175) ++seen["behind"];
      if (std::abs(std::abs(azimuth) - 90) < 5) ++seen["sides"];
    }
    return seen;
  };
  LidarConfig without = config.lidar;
  without.vehicle_body_length = 0;
  auto with_body = count(config.lidar), no_body = count(without);
  EXPECT_EQ(with_body["ahead"], 0u);
  EXPECT_EQ(with_body["behind"], 0u);
  EXPECT_GT(no_body["ahead"], 20u);
  EXPECT_GT(no_body["behind"], 20u);
  EXPECT_EQ(with_body["sides"], no_body["sides"]) << "the body is narrower than the lowest beams' cone";
  EXPECT_GT(with_body["sides"], 20u);
}

TEST(SimulationScan, GrazingReturnsFollowTheIntensityModel) {
  // Detection reads the received power with the intensity model's incidence term: with
  // the reflectance model's weak term, the road far ahead at grazing incidence stays
  // visible; with a Lambertian term (weight 1) most of it is lost.
  SimulationConfig config = quickConfig();
  config.traffic_cars = 0;
  config.lidar = lidarPreset("hdl64");
  config.lidar.points_per_second = 64 * 720 * 10;
  auto farGround = [&](double weight) {
    SimulationConfig c = config;
    c.lidar.intensity_incidence_weight = weight;
    const PointCloud cloud = Simulation(tinyTown(), c).scan(2);
    std::size_t n = 0;
    for (const Eigen::Vector3f& p : cloud.points) {
      const double elevation = std::asin(p.z() / p.norm()) * 180 / M_PI;
      n += elevation < -3 && elevation > -5 && p.norm() > 20;
    }
    return n;
  };
  EXPECT_NEAR(incidenceTerm(config.lidar, 0.1), 0.82, 1e-12);
  const std::size_t weak = farGround(0.2), lambertian = farGround(1.0);
  EXPECT_GT(weak, 1.5 * lambertian + 20) << weak << " vs " << lambertian;
}

TEST(SimulationScan, SameSeedSameBytesOnAnyThreadCount) {
  const fs::path dir = test::scratchDir();
  SimulationConfig config = quickConfig();
  config.lidar.noise_stddev = 0.05;
  config.lidar.dropoff_general_rate = 0.2;
  config.format = PlyFormat::BinaryLittleEndian;
  simulate(config, dir / "a", {"simulate"});
  {
    tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    simulate(config, dir / "b", {"simulate"});
  }
  config.seed = 2;
  simulate(config, dir / "c", {"simulate"});
  auto a = filesUnder(dir / "a"), b = filesUnder(dir / "b"), c = filesUnder(dir / "c");
  // The output marker records when it was written; everything else must be the same.
  for (auto* files : {&a, &b, &c}) ASSERT_EQ(files->erase(kOutputMarker), 1u);
  ASSERT_EQ(a.size(), 2u * 4u + 3u);
  EXPECT_TRUE(a == b) << "same seed, different thread count: different bytes";
  EXPECT_NE(a.at("pointclouds/000003.ply"), c.at("pointclouds/000003.ply"));
  EXPECT_NE(a.at("actortransforms/000003.txt"), c.at("actortransforms/000003.txt"));
}

TEST(SimulationScan, CarlaDropoffAndSweepTiming) {
  SimulationConfig config = quickConfig();
  config.lidar = lidarPreset("carla-default");
  config.frames = 2;
  const Simulation sim(tinyTown(), config);
  const double share = static_cast<double>(sim.raysCast(1)) / config.lidar.raysPerFrame();
  EXPECT_NEAR(share, 1 - 0.45, 0.03);
  const PointCloud cloud = sim.scan(1);
  ASSERT_FALSE(cloud.empty());
  EXPECT_LE(cloud.size(), sim.raysCast(1));
  for (float i : cloud.intensity) {
    EXPECT_GT(i, std::exp(-0.004f * 10.001f));  // CARLA's model: exp(-a d) within range 10 m
    EXPECT_LE(i, 1.0f);
  }
  const auto [lo, hi] = std::minmax_element(cloud.time.begin(), cloud.time.end());
  EXPECT_NEAR(*lo, -0.1, 1e-3);
  EXPECT_LT(*hi, 0.0f);
}

// The ego drives like a car: 0-50 km/h, turns at intersections, climbs the hill, with
// yaw and speed that change smoothly.
TEST(SimulationRoute, RealisticDriving) {
  SimulationConfig config;
  config.town = "downtown";
  config.frames = 1800;  // 3 minutes
  const Simulation sim(std::make_shared<const Town>(loadTown("downtown")), config);
  double max_speed = 0, turned = 0, z_min = 1e9, z_max = -1e9, max_pitch = 0;
  double prev_yaw = 0, prev_speed = 0;
  for (std::size_t k = 0; k < sim.frameCount(); ++k) {
    const double t = sim.frameTimestamp(k);
    const Pose pose = sim.vehiclePose(t);
    const RollPitchYaw rpy = rpyFromRotation(pose.linear());
    const double speed = sim.egoSpeed(t);
    max_speed = std::max(max_speed, speed);
    z_min = std::min(z_min, pose.translation().z());
    z_max = std::max(z_max, pose.translation().z());
    max_pitch = std::max(max_pitch, std::abs(rpy.pitch));
    if (k > 0) {
      const double dyaw = wrapAngle(rpy.yaw - prev_yaw);
      EXPECT_LT(std::abs(dyaw), 0.12) << "yaw jumps at frame " << k;  // < 70 deg/s
      EXPECT_LT(std::abs(speed - prev_speed), 0.1 * 8.0 + 1e-6) << "speed jumps at frame " << k;
      turned += std::abs(dyaw);
    }
    prev_yaw = rpy.yaw;
    prev_speed = speed;
  }
  EXPECT_EQ(sim.egoSpeed(0), 0.0);
  EXPECT_LE(max_speed, 50 / 3.6 + 0.05);
  EXPECT_GT(max_speed, 35 / 3.6);
  EXPECT_GT(turned, M_PI) << "at least two turns in three minutes";
  EXPECT_GT(z_max - z_min, 1.0) << "the route climbs";
  EXPECT_GT(max_pitch, 0.5 * M_PI / 180);
  EXPECT_GT(sim.egoDistance(sim.frameTimestamp(sim.frameCount() - 1)), 500.0);
  EXPECT_EQ(sim.egoRoute(1.0).size(), static_cast<std::size_t>(std::ceil(sim.egoRouteLength())) + 1);
}

// --route loop: right turns only, around one block of the town, lap after lap: the route
// comes back to its start once per lap, all laps the same length, and a loop the grid
// cannot hold is refused naming the town.
TEST(SimulationRoute, LoopRoutesComeBackLapAfterLap) {
  SimulationConfig config = quickConfig();
  config.frames = 2;
  config.route_length = 1000;
  config.loop_columns = config.loop_rows = 1;
  const Simulation sim(tinyTown(), config);
  const std::vector<Eigen::Vector3d> route = sim.egoRoute(0.5);
  ASSERT_GT(route.size(), 100u);
  std::vector<double> returns;  // arc length of each return to the start after leaving it
  bool away = false;
  double turned = 0;
  for (std::size_t k = 1; k < route.size(); ++k) {
    const double distance = (route[k] - route.front()).head<2>().norm();
    if (distance > 20) away = true;
    if (away && distance < 1.0) {
      returns.push_back(0.5 * k);
      away = false;
    }
    if (k + 1 < route.size()) {
      const Eigen::Vector2d a = (route[k] - route[k - 1]).head<2>(), b = (route[k + 1] - route[k]).head<2>();
      turned += std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));  // counter-clockwise positive
    }
  }
  ASSERT_GE(returns.size(), 3u) << "a 1000 m route around one block of the tiny town";
  const double lap = returns[0];
  for (std::size_t i = 1; i < returns.size(); ++i) EXPECT_NEAR(returns[i] - returns[i - 1], lap, 2.0);
  EXPECT_NEAR(turned, -2 * M_PI * returns.size(), 0.5 * M_PI) << "clockwise: right turns only, one turn a lap";
  EXPECT_LT(lap, 2 * (50 + 50) + 60) << "around one block";

  config.loop_columns = 3;
  EXPECT_NE(test::errorOf([&] { Simulation(tinyTown(), config); }).find("does not fit the town's 2 x 2 blocks"),
            std::string::npos);
}

TEST(SimulationRoute, RouteLengthEndsTheRecording) {
  SimulationConfig config = quickConfig();
  config.frames.reset();
  config.route_length = 80;
  const Simulation sim(tinyTown(), config);
  EXPECT_GE(sim.egoRouteLength(), 80.0);
  const double end = sim.frameTimestamp(sim.frameCount() - 1);
  EXPECT_NEAR(sim.egoDistance(end), sim.egoRouteLength(), 1.0);
  EXPECT_LT(sim.egoSpeed(end), 0.05);
}
