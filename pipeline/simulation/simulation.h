#pragma once
// lidarloc's built-in urban LIDAR simulator: a procedural town (town.h), an ego
// vehicle driving a random route through it among moving traffic, and a spinning
// LIDAR with CARLA's ray-cast sensor model (lidar.h), cast with Embree on all cores.
//
//   Simulation sim(std::make_shared<Town>(loadTown("downtown")), config);
//   PointCloud scan = sim.scan(0);          // right-handed sensor frame, per-point times
//   Pose truth = sim.sensorPose(sim.frameTimestamp(0));
//
// or write a whole recording in the thesis/CARLA layout with simulate(config, dir).
//
// Times: the simulation starts at t = 0 with the ego vehicle at rest. Frame k has
// timestamp frameTimestamp(k); its rays were cast during the step before it, each at
// its own time, from the sensor pose of that time (the vehicle moves during a sweep).
// Each point is in the sensor frame of its own time; PointCloud::time holds that time
// relative to the frame timestamp, in [-1/fps, 0). (SimulationConfig::sweep_motion
// false casts CARLA's way instead: a whole frame from the pose at its timestamp.)
//
// Same configuration (seed included) => the same points, bit for bit, on any number
// of threads.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/scan_io.h"
#include "pipeline/simulation/lidar.h"
#include "pipeline/simulation/mesh.h"
#include "pipeline/simulation/town.h"

namespace lidarloc::sim {

struct SimulationConfig {
  std::string town = "downtown";           // name in assets/towns/ or path to a .json
  std::optional<std::uint64_t> town_seed;  // overrides the town file's layout_seed
  std::uint64_t seed = 1;                  // route, traffic and sensor noise
  // Traffic and sensor noise only, when given: the same route as `seed` driven again
  // among other traffic (to localize one drive in a map made from another).
  std::optional<std::uint64_t> traffic_seed;
  std::uint64_t trafficSeed() const { return traffic_seed.value_or(seed); }
  // Frames to simulate. Without it: until the ego has stopped at the end of
  // route_length, or 100 frames when that is not given either.
  std::optional<std::size_t> frames;
  // The ego's route length in metres; it brakes to a halt at the end. Without it the
  // route is long enough for all frames.
  std::optional<double> route_length;
  // The ego's route: random (0 x 0), or a closed loop of right turns around this many
  // blocks (columns x rows), lap after lap, for drives that revisit places.
  int loop_columns = 0, loop_rows = 0;
  std::optional<int> traffic_cars;  // overrides the town's number
  // true: each column of rays is cast from the sensor pose of its own time, as a
  // spinning sensor on a moving car sees the world (points carry their times).
  // false: the whole frame is cast from the pose at its timestamp, as CARLA does; the
  // scans then have no per-point times.
  bool sweep_motion = true;
  LidarConfig lidar = lidarPreset("hdl64");
  // The ideal world: the sensor without its real-sensor models (idealSensor) in a town
  // without its surface models (loadTown with ideal = true), for exact geometry.
  bool ideal = false;
  PlyFormat format = PlyFormat::Ascii;
};

// A vehicle of the moving traffic at one instant.
struct TrafficCar {
  Pose pose;             // origin on the ground under the car's centre, x forward
  Eigen::Vector3d size;  // length, width, height
};

class Simulation {
 public:
  Simulation(std::shared_ptr<const Town> town, const SimulationConfig& config);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  const Town& town() const;
  const SimulationConfig& config() const;
  // The sensor as simulated: config().lidar, or its ideal twin.
  const LidarConfig& sensor() const;

  std::size_t frameCount() const;
  double frameTimestamp(std::size_t frame) const;

  // Ground truth at any time t >= 0 (world frame, right-handed).
  Pose vehiclePose(double t) const;
  Pose sensorPose(double t) const;
  Pose mount() const;               // sensor on the vehicle
  double egoSpeed(double t) const;  // m/s

  // The ego's planned route on the ground, a point every `spacing` metres.
  std::vector<Eigen::Vector3d> egoRoute(double spacing = 1.0) const;
  double egoRouteLength() const;
  // Distance the ego has driven by time t.
  double egoDistance(double t) const;

  std::vector<TrafficCar> traffic(double t) const;
  TriangleMesh trafficMesh(double t) const;

  // One frame's scan. Thread-safe; uses all cores.
  PointCloud scan(std::size_t frame) const;
  // Rays cast for that frame (those not dropped before casting), for rates.
  std::size_t raysCast(std::size_t frame) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct SimulationSummary {
  std::size_t frames = 0;
  std::size_t points_total = 0, points_min = 0, points_max = 0;
  std::size_t rays_cast = 0;
  double duration = 0;       // simulated seconds
  double driven_length = 0;  // metres
  double wall_seconds = 0;
};

// Writes a recording in the thesis/CARLA layout into out_dir (atomically: until it is
// complete only out_dir.partial-<pid> exists): pointclouds/NNNNNN.ply (CARLA's
// left-handed sensor frame, x y z I time), actortransforms/NNNNNN.txt (vehicle pose,
// CARLA convention), relative_transform.txt (mount), traffic.txt (kTrafficFile),
// recording.json. Progress on stderr.
SimulationSummary simulate(const SimulationConfig& config, const std::filesystem::path& out_dir,
                           const OutputPolicy& policy);

// traffic.txt of a simulated recording: every traffic car at every frame's timestamp,
// in lidarloc's right-handed world frame (the frame of the recording's ground truth),
// a line "frame timestamp car x y z roll pitch yaw length width height" (seconds,
// metres, degrees; the pose's origin on the ground under the car's centre).
inline constexpr const char* kTrafficFile = "traffic.txt";
struct RecordedTrafficCar {
  std::size_t frame = 0;
  double timestamp = 0;
  int car = 0;
  TrafficCar state;
};
// The traffic file of a simulated recording; nullopt when the folder has none (not
// simulated, or by a lidarloc before it wrote one); InputError on a malformed line.
std::optional<std::vector<RecordedTrafficCar>> readRecordedTraffic(const std::filesystem::path& recording_dir);

// The town a simulated recording was made in, as its recording.json names it (this
// module writes that file and is the one that reads it).
struct RecordedTown {
  std::string name;
  std::string town;  // what loadTown takes to build it again: the scene file's path, or a built-in name
  std::optional<std::uint64_t> layout_seed;
  std::string source_hash;  // townSourceHash() of the town file then; empty when not recorded
  bool ideal = false;       // made in the ideal world
};
// nullopt for a folder without recording.json, or one that names no town (not made by
// the simulator); InputError for a recording.json that is not valid.
std::optional<RecordedTown> readRecordedTown(const std::filesystem::path& recording_dir);
// The town file's hash as recording.json records it.
std::string townSourceHash(const Town& town);

}  // namespace lidarloc::sim
