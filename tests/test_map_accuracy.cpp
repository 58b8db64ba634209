// Map accuracy (`lidarloc map-eval`): distances to the town's true surfaces against a
// brute-force oracle, vegetation volumes, completeness, moving objects told apart by
// the recording's traffic file, reference maps, and the CLI.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/localization/map_accuracy.h"
#include "pipeline/localization/map_building.h"
#include "pipeline/recording/recording.h"
#include "pipeline/simulation/random.h"
#include "pipeline/simulation/simulation.h"
#include "tests/mesh_distance.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;

namespace {

const std::string kTinyTown = std::string(LIDARLOC_TEST_DATA_DIR) + "/towns/tiny.json";

const sim::Town& tinyTown() {
  static const sim::Town town = sim::loadTown(kTinyTown);
  return town;
}
const sim::Town& idealTinyTown() {
  static const sim::Town town = sim::loadTown(kTinyTown, std::nullopt, true);
  return town;
}

PriorMap mapOf(std::vector<Eigen::Vector3f> points, double resolution = 0.1) {
  PriorMap map;
  map.cloud.points = std::move(points);
  map.cloud.intensity.assign(map.cloud.points.size(), 0.f);
  map.resolution = resolution;
  map.frame = "test";
  return map;
}

Eigen::Vector3f outwardNormal(const sim::TriangleMesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  return (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
      .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]])
      .normalized();
}

Eigen::Vector3f centroid(const sim::TriangleMesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  return (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3;
}

}  // namespace

// Points scattered up to 0.8 m around the town's triangles: each distance is the
// oracle's (Ericson's closest point, over a grid of triangles, no Embree).
TEST(MapAccuracy, DistancesAreThoseOfABruteForceOracle) {
  const sim::Town& town = idealTinyTown();
  const sim::TriangleMesh& mesh = town.mesh();
  sim::Rng rng(5);
  std::vector<Eigen::Vector3f> points;
  for (int k = 0; k < 3000; ++k) {
    const std::size_t t = rng.below(static_cast<int>(mesh.triangleCount()));
    const auto& tri = mesh.triangles[t];
    double u = rng.uniform(), v = rng.uniform();
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3f on = mesh.vertices[tri[0]] + float(u) * (mesh.vertices[tri[1]] - mesh.vertices[tri[0]]) +
                               float(v) * (mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
    const Eigen::Vector3f direction =
        Eigen::Vector3f(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))).normalized();
    points.push_back(on + float(rng.uniform(0, 0.8)) * direction);
  }
  const PriorMap map = mapOf(points);
  MapAccuracyOptions options;
  options.max_distance = 1.0;
  const MapAccuracy a = mapAccuracyInTown(map, town, {}, nullptr, options);
  ASSERT_EQ(a.distance.size(), points.size());
  const test::SurfaceDistance oracle(mesh);
  double largest = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double expected = std::min(oracle(points[i].cast<double>()), options.max_distance);
    ASSERT_NEAR(a.distance[i], expected, 1e-3) << "point " << i;
    largest = std::max(largest, expected);
  }
  EXPECT_GT(largest, 0.6);
  EXPECT_EQ(a.static_points.count, points.size());
  EXPECT_FALSE(a.moving_known);
}

// A crown is a volume: points inside lie on the world, points outside are as far as
// its surface. In the ideal town, where crowns are solid, inside is off the world.
TEST(MapAccuracy, PointsInsideATreeCrownLieOnTheWorld) {
  const sim::TriangleMesh& mesh = tinyTown().mesh();
  std::vector<Eigen::Vector3f> inside, outside;
  for (std::size_t t = 0; t < mesh.triangleCount() && inside.size() < 200; t += 7) {
    if (mesh.surface[t] != sim::Surface::TreeCrown) continue;
    inside.push_back(centroid(mesh, t) - 0.3f * outwardNormal(mesh, t));
    outside.push_back(centroid(mesh, t) + 0.3f * outwardNormal(mesh, t));
  }
  ASSERT_GT(inside.size(), 20u) << "the tiny town should have trees";
  const MapAccuracy real = mapAccuracyInTown(mapOf(inside), tinyTown(), {}, nullptr, {});
  const MapAccuracy ideal = mapAccuracyInTown(mapOf(inside), idealTinyTown(), {}, nullptr, {});
  const MapAccuracy beside = mapAccuracyInTown(mapOf(outside), tinyTown(), {}, nullptr, {});
  EXPECT_EQ(real.static_points.max, 0.0);
  EXPECT_GT(ideal.static_points.median, 0.2);
  EXPECT_NEAR(beside.static_points.median, 0.3, 0.05);
}

// The survey map lies on the town; moved by 0.4 m along each axis (the town's walls
// and ground are axis-aligned) it is about that far off, and with its western half
// gone it covers about half of what it covered.
TEST(MapAccuracy, ShiftsAndGapsShowInAccuracyAndCompleteness) {
  const sim::Town& town = tinyTown();
  const PriorMap survey = surveyMap(town, {});
  const std::vector<Eigen::Vector3f> viewpoints = surveyPositions(town);
  MapAccuracyOptions options;
  options.completeness_radius = 0.4;  // the survey's 0.5 m voxels
  options.view_range = kSurveyRange;
  const MapAccuracy full = mapAccuracyInTown(survey, town, viewpoints, nullptr, options);
  EXPECT_LT(full.static_points.median, 0.02);
  EXPECT_GT(full.completeness, 0.85);
  EXPECT_GT(full.visible_area, 1000.0);
  EXPECT_EQ(full.viewpoints, viewpoints.size());

  std::vector<Eigen::Vector3f> moved = survey.cloud.points, east;
  for (Eigen::Vector3f& p : moved) p += Eigen::Vector3f(0.4f, 0.4f, 0.4f);
  const MapAccuracy off = mapAccuracyInTown(mapOf(moved, 0.5), town, viewpoints, nullptr, options);
  EXPECT_GT(off.static_points.median, 0.3);
  EXPECT_LT(off.static_points.median, 0.41);
  EXPECT_LT(off.completeness, 0.5 * full.completeness);

  std::vector<float> xs;
  for (const Eigen::Vector3f& p : survey.cloud.points) xs.push_back(p.x());
  std::nth_element(xs.begin(), xs.begin() + xs.size() / 2, xs.end());
  const float middle = xs[xs.size() / 2];
  for (const Eigen::Vector3f& p : survey.cloud.points)
    if (p.x() > middle) east.push_back(p);
  const MapAccuracy half = mapAccuracyInTown(mapOf(east, 0.5), town, viewpoints, nullptr, options);
  EXPECT_EQ(half.visible_samples, full.visible_samples) << "the surfaces seen do not depend on the map";
  EXPECT_GT(half.completeness, 0.3 * full.completeness);
  EXPECT_LT(half.completeness, 0.7 * full.completeness);
  EXPECT_LT(half.static_points.median, 0.02);
}

// A map in a frame of its own (moved and turned off the town's) is put back by --align,
// and is then as accurate as before.
TEST(MapAccuracy, AlignmentPutsAMapInItsOwnFrameBackOnTheTown) {
  const sim::Town& town = tinyTown();
  const PriorMap survey = surveyMap(town, {});
  Pose offset = Pose::Identity();
  offset.linear() = Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d(0.2, 0.1, 1).normalized()).toRotationMatrix();
  offset.translation() = Eigen::Vector3d(0.3, -0.2, 0.1);
  std::vector<Eigen::Vector3f> moved;
  for (const Eigen::Vector3f& p : survey.cloud.points) moved.push_back(offset.cast<float>() * p);
  MapAccuracyOptions options;
  const MapAccuracy plain = mapAccuracyInTown(mapOf(moved, 0.5), town, {}, nullptr, options);
  options.align = true;
  const MapAccuracy aligned = mapAccuracyInTown(mapOf(moved, 0.5), town, {}, nullptr, options);
  ASSERT_TRUE(aligned.alignment);
  EXPECT_FALSE(plain.alignment);
  const Pose residual = *aligned.alignment * offset;
  EXPECT_LT(residual.translation().norm(), 0.02);
  EXPECT_LT(rotationAngle(residual.linear()), 0.02 * M_PI / 180);
  EXPECT_GT(plain.static_points.median, 0.1);
  EXPECT_LT(aligned.static_points.median, 0.02);
}

// traffic.txt of a simulated drive tells the cars left in a map apart: every point
// counted as moving lies in a car's box by the simulation's own traffic.
TEST(MapAccuracy, MovingObjectsAreCountedApartByTheRecordingsTraffic) {
  const fs::path dir = test::scratchDir() / "drive";
  sim::SimulationConfig config;
  config.town = kTinyTown;
  config.seed = 7;
  config.frames = 40;
  config.traffic_cars = 10;
  config.format = PlyFormat::BinaryLittleEndian;
  sim::simulate(config, dir, {"simulate", {}, false});
  const Recording recording = Recording::open(dir);
  std::vector<std::optional<Pose>> poses;
  std::vector<Eigen::Vector3d> route;
  for (const FrameInfo& f : recording.frames())
    poses.push_back(f.ground_truth), route.push_back(f.ground_truth->translation());
  RecordingMapOptions map_options;
  map_options.resolution = 0.2;
  map_options.remove_moving = false;
  const PriorMap map = mapFromRecording(recording, poses, map_options);
  const std::optional<std::vector<sim::RecordedTrafficCar>> traffic = sim::readRecordedTraffic(dir);
  ASSERT_TRUE(traffic);
  EXPECT_EQ(traffic->size() % recording.size(), 0u);

  const std::vector<Eigen::Vector3f> viewpoints = viewpointsAlong(route, 2.0);
  const MapAccuracy told = mapAccuracyInTown(map, tinyTown(), viewpoints, &*traffic, {});
  const MapAccuracy blind = mapAccuracyInTown(map, tinyTown(), viewpoints, nullptr, {});
  ASSERT_TRUE(told.moving_known);
  EXPECT_GT(told.moving_points.count, 100u);
  EXPECT_GT(told.moving_points.median, 0.3);
  EXPECT_LT(told.static_points.p95, blind.static_points.p95);
  EXPECT_EQ(told.completeness, blind.completeness);

  const sim::Simulation drive(std::make_shared<const sim::Town>(tinyTown()), config);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < map.cloud.size(); ++i) {
    if (!told.moving[i]) continue;
    bool in_a_box = false;
    for (std::size_t k = 0; k < drive.frameCount() && !in_a_box; ++k)
      for (const sim::TrafficCar& car : drive.traffic(drive.frameTimestamp(k))) {
        const Eigen::Vector3d q = car.pose.inverse() * map.cloud.points[i].cast<double>();
        if (std::abs(q.x()) <= car.size.x() / 2 + 0.3 && std::abs(q.y()) <= car.size.y() / 2 + 0.3 && q.z() > 0 &&
            q.z() < car.size.z() + 0.3)
          in_a_box = true;
      }
    ASSERT_TRUE(in_a_box) << "map point " << i << " is counted as moving";
    if (++checked == 300) break;
  }
}

TEST(MapAccuracy, AgainstAReferenceMap) {
  const PriorMap survey = surveyMap(tinyTown(), {});
  PriorMap reference = survey;
  reference.folder = "survey";
  MapAccuracyOptions options;
  options.completeness_radius = 0.05;
  const MapAccuracy same = mapAccuracyAgainstReference(survey, reference, options);
  EXPECT_EQ(same.static_points.max, 0.0);
  EXPECT_EQ(same.completeness, 1.0);

  // Lifted by 0.2 m: the ground (most of the map) is 0.2 m off its plane, though its
  // nearest voxel centroids lie 0.2-0.4 m away; nothing is within 5 cm any more.
  std::vector<Eigen::Vector3f> lifted = survey.cloud.points;
  for (Eigen::Vector3f& p : lifted) p.z() += 0.2f;
  const MapAccuracy up = mapAccuracyAgainstReference(mapOf(lifted, 0.5), reference, options);
  EXPECT_NEAR(up.static_points.median, 0.2, 0.02);
  EXPECT_LT(up.completeness, 0.05);
}

TEST(RecordedTraffic, MalformedLinesNameTheFileAndLine) {
  const fs::path dir = test::scratchDir() / "recording";
  fs::create_directories(dir);
  EXPECT_FALSE(sim::readRecordedTraffic(dir));
  std::ofstream(dir / sim::kTrafficFile) << "# header\n0 0.1 0 1 2 3 0 0 90 4.5 1.8 1.5\n1 0.2 0 1 2 3 0 0\n";
  try {
    sim::readRecordedTraffic(dir);
    FAIL() << "a short line was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("traffic.txt:3"), std::string::npos) << e.what();
  }
  std::ofstream(dir / sim::kTrafficFile) << "0 0.1 0 1 2 3 0 0 90 4.5 1.8 1.5\n";
  const auto cars = sim::readRecordedTraffic(dir);
  ASSERT_TRUE(cars);
  ASSERT_EQ(cars->size(), 1u);
  EXPECT_NEAR((*cars)[0].state.pose.translation().y(), 2.0, 1e-12);
  EXPECT_NEAR((*cars)[0].state.pose.linear()(1, 0), 1.0, 1e-9) << "yaw 90 degrees turns x to y";
}

TEST(MapEvalCli, WritesMetricsAndFiguresAndRefusesWhatDoesNotFit) {
  const fs::path dir = test::scratchDir();
  const std::string rec = (dir / "rec").string(), map = (dir / "map").string();
  ASSERT_EQ(test::runCli("--quiet simulate --town " + kTinyTown + " --frames 20 --format binary --out " + rec), 0);
  ASSERT_EQ(test::runCli("--quiet map " + rec + " --voxel 0.2 --out " + map), 0);
  const fs::path out = dir / "eval";
  ASSERT_EQ(test::runCli("map-eval " + map + " --town " + kTinyTown + " --out " + out.string(), dir / "ok"), 0);
  const nlohmann::json metrics = readJsonFile(out / "metrics.json");
  EXPECT_GT(metrics["accuracy"]["static"]["points"].get<std::size_t>(), 1000u);
  EXPECT_LT(metrics["accuracy"]["static"]["median_m"].get<double>(), 0.05);
  EXPECT_FALSE(metrics["accuracy"]["moving_objects"].is_null());
  EXPECT_GT(metrics["completeness"]["share"].get<double>(), 0.2);
  EXPECT_GE(metrics["completeness"]["viewpoints"].get<std::size_t>(), 2u);
  EXPECT_TRUE(fs::is_regular_file(out / "metrics.md"));
  EXPECT_GT(fs::file_size(out / "figures" / "map_accuracy.png"), 10000u);

  const fs::path refused = dir / "refused";
  EXPECT_NE(test::runCli("map-eval " + map + " --town downtown --out " + refused.string(), dir / "other-town"), 0);
  EXPECT_NE(test::readText(dir / "other-town.err").find("was made in the town"), std::string::npos);
  EXPECT_NE(test::runCli("map-eval " + map + " --out " + refused.string(), dir / "no-town"), 0);
  EXPECT_NE(test::readText(dir / "no-town.err").find("--town NAME"), std::string::npos);
  EXPECT_FALSE(fs::exists(refused));
  // The drive the map names is an input: never an output, --force or not.
  EXPECT_NE(test::runCli("map-eval " + map + " --town " + kTinyTown + " --out " + rec + " --force", dir / "onto-rec"),
            0);
  EXPECT_NE(test::readText(dir / "onto-rec.err").find("input"), std::string::npos)
      << test::readText(dir / "onto-rec.err");
  EXPECT_TRUE(fs::is_directory(fs::path(rec) / "pointclouds"));
}
