#include "pipeline/simulation/simulation.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <nlohmann/json.hpp>

#include "lidarloc/version.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/progress.h"
#include "pipeline/common/text_lines.h"
#include "pipeline/geometry/carla.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/simulation/motion.h"
#include "pipeline/simulation/random.h"
#include "pipeline/simulation/raycaster.h"
#include "pipeline/simulation/route.h"
#include "pipeline/simulation/vehicles.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::sim {
namespace fs = std::filesystem;
namespace {

constexpr std::size_t kDefaultFrames = 100;
// Separate random streams, so that e.g. more traffic does not change the ego's route.
enum Stream : std::uint64_t { kEgoRoute = 1, kTraffic = 2, kSensor = 3 };
enum RayDraw : std::uint64_t {
  kGeneralDrop = 0,
  kNoiseA = 1,
  kIntensityDrop = 3,
  kGrass = 4,
  kMixedSide = 5,
  kMixedStraddle = 6,
  kMixedShare = 7,
  kDetection = 8,
  kLeafFill = 9,
  kVegetation = 16,  // + pass
};

struct TrafficVehicle {
  CarShape shape;
  TriangleMesh model;
};

constexpr int kMaxVegetationPasses = 6;
// A gap in range to the next column that counts as a depth edge (below it, the
// footprint's spread over one surface is the footprint noise).
constexpr double kMinDepthEdge = 0.1;
constexpr float kPastFace = 1e-3f;  // m: a recast starts just beyond the face it hit
// |cos| between a ray and the leaves it stops on inside a crown: the mean over random
// leaf orientations.
constexpr float kLeafCosine = 0.5f;
// A return from inside a crown, a hedge or grass comes from leaves that fill only part
// of the footprint: its apparent reflectivity is the leaves' times that share,
// uniform in [kLeafFillMin, 1].
constexpr double kLeafFillMin = 0.2;

// What one ray brought back before the sensor's own effects.
struct Return {
  double distance = 0;  // m along the true ray direction
  float cos_incidence = 0;
  float reflectivity = 0;
  bool valid = false;
};

// Received power relative to a 10 % target at normal incidence at `detection_range`:
// r, with the incidence term of the intensity model (the power the intensity reports).
// A return is detected with probability 1 / (1 + r^-4), half of the time at r = 1,
// 94 % at r = 2, and always from r = 10 (99.99 %) and from retroreflectors.
// The direction in the sensor frame (y left) of an azimuth in CARLA's sense (towards +y
// right) and an elevation, radians.
Eigen::Vector3f directionOf(double azimuth, double elevation) {
  const double c = std::cos(elevation);
  return Eigen::Vector3d(c * std::cos(azimuth), -c * std::sin(azimuth), std::sin(elevation)).cast<float>();
}

double detectionProbability(const LidarConfig& lidar, const Return& r) {
  if (lidar.detection_range <= 0 || r.reflectivity > 1) return 1;
  const double received = r.reflectivity * incidenceTerm(lidar, r.cos_incidence) / (r.distance * r.distance);
  const double ratio = received * (lidar.detection_range * lidar.detection_range) / 0.1;
  if (ratio >= 10) return 1;
  if (!(ratio > 0)) return 0;
  return 1 / (1 + 1 / (ratio * ratio * ratio * ratio));
}

// Each ray's random draws: one key per ray and frame, one SplitMix64 round each for the
// key and a draw (this runs for every ray of a sweep).
struct RayDraws {
  std::uint64_t frame_key;
  std::uint64_t key(std::size_t ray) const { return splitmix64(frame_key ^ (ray * 0xd1b54a32d192ed03ULL)); }
  static double from(std::uint64_t key, std::uint64_t what) {
    return unitFromBits(splitmix64(key ^ (what * 0x9e3779b97f4a7c15ULL)));
  }
  double operator()(std::size_t ray, std::uint64_t what) const { return from(key(ray), what); }
};
}  // namespace

struct Simulation::Impl {
  std::shared_ptr<const Town> town;
  SimulationConfig config;
  std::size_t frames = 0;
  std::vector<Driver> drivers;  // [0] is the ego vehicle
  std::vector<Motion> motions;
  CarShape ego_shape = carShapes()[1];
  std::vector<TrafficVehicle> traffic;
  Pose mount = Pose::Identity();
  std::unique_ptr<RayCaster> caster;
  LidarConfig lidar;  // the configuration's sensor, or its ideal twin
  std::vector<LaserCalibrationError> calibration;
  std::vector<float> cos_elevation, sin_elevation;            // nominal
  std::vector<float> cos_true_elevation, sin_true_elevation;  // with the calibration error
  std::vector<float> cos_azimuth_error, sin_azimuth_error;
  std::vector<float> emitter_heights;  // m above the sensor's origin, along its z
  std::vector<char> may_hit_body;      // per laser: whether some azimuth meets the body

  Pose vehiclePose(double t) const {
    const PathPoint p = drivers[0].route.path.at(motions[0].distanceAt(t));
    return groundedPose(*town, p.position, p.heading, ego_shape.wheelbase(), ego_shape.track());
  }

  Eigen::Isometry3d trafficPose(std::size_t i, double t) const {
    const PathPoint p = drivers[i + 1].route.path.at(motions[i + 1].distanceAt(t));
    return groundedPose(*town, p.position, p.heading, traffic[i].shape.wheelbase(), traffic[i].shape.track());
  }

  bool rayActive(std::size_t frame, std::size_t ray) const {
    const double rate = lidar.dropoff_general_rate;
    return !(rate > 0 && unitFromBits(hashKey(config.trafficSeed() ^ kSensor, frame, ray, kGeneralDrop)) < rate);
  }

  TriangleMesh trafficMesh(double t) const {
    TriangleMesh mesh;
    for (std::size_t i = 0; i < traffic.size(); ++i) appendTransformed(mesh, traffic[i].model, trafficPose(i, t));
    return mesh;
  }

  // The stages of a sweep (see Simulation::scan).
  struct VegetationScratch {
    std::vector<Ray> rays;
    std::vector<Hit> hits;
    std::vector<int> lasers;
    std::vector<double> free_paths;
    std::vector<char> inside;
  };
  void castSweep(std::size_t frame, double t_end, double step, const RayDraws& draw, std::vector<Return>& returns,
                 std::vector<float>& azimuths) const;
  // ray_ids: each ray's index in the sweep (its random draws).
  void throughVegetation(const std::vector<Ray>& rays, std::vector<Hit>& hits, const std::vector<std::size_t>& ray_ids,
                         const RayDraws& draw, const RayCaster::Moving* moving, VegetationScratch& next) const;
  Return onSurface(const Ray& ray, const Hit& hit, std::size_t ray_index, const RayDraws& draw) const;
  // Whether a laser's direction (in the sensor frame), fired from its emitter, meets the vehicle's own body.
  bool hitsOwnBody(const Eigen::Vector3f& local_direction, float emitter_height) const;
  // Whether a laser at this true elevation (radians) meets the body at any azimuth.
  bool mayHitOwnBody(double elevation, float emitter_height) const;
  void mixPixels(const RayDraws& draw, std::vector<Return>& returns) const;
  PointCloud readOut(double t_end, double step, const RayDraws& draw, const std::vector<Return>& returns,
                     const std::vector<float>& azimuths) const;
};

Simulation::Simulation(std::shared_ptr<const Town> town, const SimulationConfig& config)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  validate(config.lidar);
  if (config.frames && *config.frames == 0) throw Error("frames must be at least 1");
  if (config.ideal && !town->ideal())
    throw Error("an ideal simulation needs an ideal town (loadTown with ideal = true)");
  if (config.route_length && !(*config.route_length >= 10 && *config.route_length <= 1e6))
    throw Error("route length must be between 10 m and 1000 km");
  if (config.traffic_cars && (*config.traffic_cars < 0 || *config.traffic_cars > 500))
    throw Error("traffic cars must be between 0 and 500");
  m.town = std::move(town);
  m.config = config;
  m.lidar = config.ideal ? idealSensor(config.lidar) : config.lidar;
  m.mount = poseFromCarla(config.lidar.mount);
  m.calibration = laserCalibrationErrors(m.lidar);
  const std::vector<double> elevations = m.lidar.channelElevations();
  for (double height : m.lidar.channelEmitterHeights()) m.emitter_heights.push_back(static_cast<float>(height));
  for (std::size_t i = 0; i < elevations.size(); ++i) {
    const double nominal = elevations[i] * kRadiansPerDegree,
                 real = nominal + m.calibration[i].elevation * kRadiansPerDegree;
    m.cos_elevation.push_back(static_cast<float>(std::cos(nominal)));
    m.sin_elevation.push_back(static_cast<float>(std::sin(nominal)));
    m.cos_true_elevation.push_back(static_cast<float>(std::cos(real)));
    m.sin_true_elevation.push_back(static_cast<float>(std::sin(real)));
    m.cos_azimuth_error.push_back(static_cast<float>(std::cos(m.calibration[i].azimuth * kRadiansPerDegree)));
    m.sin_azimuth_error.push_back(static_cast<float>(std::sin(m.calibration[i].azimuth * kRadiansPerDegree)));
    // A rosette's laser reaches down to the field's lower edge.
    const double lowest =
        m.lidar.rosette() ? (m.lidar.lower_fov + m.calibration[i].elevation) * kRadiansPerDegree : real;
    m.may_hit_body.push_back(m.mayHitOwnBody(lowest, m.emitter_heights[i]));
  }

  const DrivingRules& rules = m.town->driving();
  const double period = config.lidar.framePeriod();
  const bool until_route_end = !config.frames && config.route_length;
  const std::size_t frames = config.frames.value_or(kDefaultFrames);
  // Simulated time: all frames, or (until the route's end) a generous bound.
  const double duration = until_route_end ? *config.route_length / 1.5 + 600 : frames * period + 1.0;

  Driver ego;
  ego.speed_limit = rules.ego_speed_limit_kmh / 3.6;
  ego.length = m.ego_shape.length;
  RouteRequest request;
  request.turn_rate = rules.turn_rate;
  request.stop_rate = rules.stop_rate;
  request.stop_seconds_min = rules.stop_seconds_min;
  request.stop_seconds_max = rules.stop_seconds_max;
  request.vehicle_length = ego.length;
  request.min_length = config.route_length.value_or(ego.speed_limit * duration + 100);
  Rng ego_rng(config.seed, kEgoRoute);
  if (config.loop_columns > 0 || config.loop_rows > 0) {
    request.loop_columns = config.loop_columns;
    request.loop_rows = config.loop_rows;
    try {
      ego.route = planRoute(*m.town, randomLoopStart(*m.town, config.loop_columns, config.loop_rows, ego_rng), request,
                            ego_rng);
    } catch (const std::invalid_argument& e) {
      throw Error(std::string("town '") + m.town->name() + "': " + e.what());
    }
  } else {
    ego.route = planRoute(*m.town, randomStart(*m.town, ego_rng), request, ego_rng);
  }
  m.drivers.push_back(ego);

  Rng traffic_rng(config.trafficSeed(), kTraffic);
  const int cars = config.traffic_cars.value_or(rules.traffic_cars);
  std::vector<Eigen::Vector2d> occupied = {ego.route.path.at(0).position};
  for (int c = 0; c < cars; ++c) {
    Driver d;
    TrafficVehicle v{randomCarShape(traffic_rng), {}};
    v.model = carModel(v.shape, randomCarPaint(traffic_rng, Surface::TrafficCar), Surface::TrafficCar,
                       m.town->surfaceModels().licence_plates);
    d.length = v.shape.length;
    d.speed_limit = traffic_rng.uniform(rules.traffic_speed_min_kmh, rules.traffic_speed_max_kmh) / 3.6;
    d.max_acceleration = traffic_rng.uniform(1.0, 2.0);
    d.start_speed = 0.6 * d.speed_limit;
    RouteRequest r = request;
    r.loop_columns = r.loop_rows = 0;
    r.vehicle_length = d.length;
    r.lane = traffic_rng.below(2);
    r.min_length = d.speed_limit * duration + 100;
    // Spawn away from everyone else; give up on this car after a few tries.
    for (int attempt = 0; attempt < 20; ++attempt) {
      GridStart start = randomStart(*m.town, traffic_rng);
      start.fraction = traffic_rng.uniform(0.1, 0.9);
      Route route = planRoute(*m.town, start, r, traffic_rng);
      const Eigen::Vector2d p = route.path.at(0).position;
      if (std::any_of(occupied.begin(), occupied.end(), [&](const Eigen::Vector2d& q) { return (p - q).norm() < 15; }))
        continue;
      occupied.push_back(p);
      d.route = std::move(route);
      m.drivers.push_back(std::move(d));
      m.traffic.push_back(std::move(v));
      break;
    }
  }

  DrivingResult driving = simulateDriving(m.drivers, duration, until_route_end);
  m.motions = std::move(driving.motions);
  if (until_route_end) {
    const double end = driving.ego_finished_at >= 0 ? driving.ego_finished_at : m.motions[0].duration();
    m.frames = std::max<std::size_t>(1, static_cast<std::size_t>(std::floor(end / period)));
  } else {
    m.frames = frames;
  }
  m.caster = std::make_unique<RayCaster>(m.town->mesh());
}

Simulation::~Simulation() = default;

const Town& Simulation::town() const { return *impl_->town; }
const SimulationConfig& Simulation::config() const { return impl_->config; }
const LidarConfig& Simulation::sensor() const { return impl_->lidar; }
std::size_t Simulation::frameCount() const { return impl_->frames; }
double Simulation::frameTimestamp(std::size_t frame) const {
  return static_cast<double>(frame + 1) * impl_->config.lidar.framePeriod();
}
Pose Simulation::vehiclePose(double t) const { return impl_->vehiclePose(t); }
Pose Simulation::sensorPose(double t) const { return impl_->vehiclePose(t) * impl_->mount; }
Pose Simulation::mount() const { return impl_->mount; }
double Simulation::egoSpeed(double t) const { return impl_->motions[0].speedAt(t); }
double Simulation::egoRouteLength() const { return impl_->drivers[0].route.path.length(); }
double Simulation::egoDistance(double t) const {
  return impl_->motions[0].distanceAt(t) - impl_->motions[0].distanceAt(0);
}

std::vector<Eigen::Vector3d> Simulation::egoRoute(double spacing) const {
  const Path& path = impl_->drivers[0].route.path;
  std::vector<Eigen::Vector3d> points;
  const auto n = static_cast<std::size_t>(std::ceil(path.length() / std::max(spacing, 0.01)));
  for (std::size_t i = 0; i <= n; ++i) {
    const Eigen::Vector2d p = path.at(path.length() * static_cast<double>(i) / static_cast<double>(n)).position;
    points.emplace_back(p.x(), p.y(), impl_->town->groundHeight(p.x(), p.y()));
  }
  return points;
}

std::vector<TrafficCar> Simulation::traffic(double t) const {
  std::vector<TrafficCar> cars;
  for (std::size_t i = 0; i < impl_->traffic.size(); ++i) {
    const CarShape& s = impl_->traffic[i].shape;
    cars.push_back({impl_->trafficPose(i, t), Eigen::Vector3d(s.length, s.width, s.height)});
  }
  return cars;
}

TriangleMesh Simulation::trafficMesh(double t) const { return impl_->trafficMesh(t); }

std::size_t Simulation::raysCast(std::size_t frame) const {
  const std::size_t rays = impl_->config.lidar.raysPerFrame();
  std::size_t active = 0;
  for (std::size_t r = 0; r < rays; ++r) active += impl_->rayActive(frame, r);
  return active;
}

// A crown or hedge is entered at its front face; inside, the ray stops after an
// exponentially distributed free path (mean 1 / extinction) or leaves through the back
// face and goes on. From a front face the ray is cast again only as far as its free
// path (a short ray is cheap): a hit there is the back face or something solid inside,
// no hit means the ray stops in the leaves. The rays of a block that go on are cast
// together.
void Simulation::Impl::throughVegetation(const std::vector<Ray>& rays, std::vector<Hit>& hits,
                                         const std::vector<std::size_t>& ray_ids, const RayDraws& draw,
                                         const RayCaster::Moving* moving, VegetationScratch& next) const {
  const SurfaceModels& world = town->surfaceModels();
  auto extinction = [&](Surface surface) {
    return surface == Surface::TreeCrown ? world.crown_extinction
           : surface == Surface::Hedge   ? world.hedge_extinction
                                         : 0.0;
  };
  next.inside.assign(hits.size(), 0);
  for (int pass = 0; pass < kMaxVegetationPasses; ++pass) {
    next.rays.clear();
    next.lasers.clear();
    next.free_paths.clear();
    for (int i = 0; i < static_cast<int>(hits.size()); ++i) {
      const Hit& hit = hits[i];
      if (next.inside[i] || !hit.valid() || extinction(hit.surface) <= 0) continue;
      const std::size_t ray_index = ray_ids[i];
      const double free_path = hit.front_facing
                                   ? -std::log(1 - draw(ray_index, kVegetation + pass)) / extinction(hit.surface)
                                   : std::numeric_limits<double>::infinity();
      Ray ray = rays[i];
      ray.origin = rays[i].origin + rays[i].direction * (hit.distance + kPastFace);
      const double remaining = rays[i].max_distance - hit.distance - kPastFace;
      ray.max_distance = static_cast<float>(std::min(remaining, free_path));
      ray.active = ray.max_distance > 0;
      next.rays.push_back(ray);
      next.lasers.push_back(i);
      next.free_paths.push_back(free_path < remaining ? free_path : -1);
    }
    if (next.rays.empty()) return;
    next.hits.resize(next.rays.size());
    caster->intersect(next.rays.data(), next.hits.data(), next.rays.size(), moving);
    for (std::size_t k = 0; k < next.lasers.size(); ++k) {
      const int i = next.lasers[k];
      Hit& hit = hits[i];
      Hit after = next.hits[k];
      if (after.valid()) {
        after.distance += hit.distance + kPastFace;
        hit = after;
      } else if (next.free_paths[k] >= 0) {
        hit.distance = static_cast<float>(hit.distance + kPastFace + next.free_paths[k]);
        hit.cos_incidence = kLeafCosine;
        hit.reflectivity *= static_cast<float>(kLeafFillMin + (1 - kLeafFillMin) * draw(ray_ids[i], kLeafFill));
        hit.normal = -rays[i].direction;
        hit.front_facing = false;  // inside: no surface details apply
        next.inside[i] = 1;
      } else {
        hit = Hit{};  // through the leaves and out of range
      }
    }
  }
}

// The surface models on one hit: the grass layer, relief and windows.
Return Simulation::Impl::onSurface(const Ray& ray, const Hit& hit, std::size_t ray_index, const RayDraws& draw) const {
  const SurfaceModels& world = town->surfaceModels();
  Return r{hit.distance, hit.cos_incidence, hit.reflectivity, true};
  const float cosine = std::max(hit.cos_incidence, 0.05f);
  if (hit.surface == Surface::Grass && world.grass_height > 0 && world.grass_extinction > 0 && hit.front_facing) {
    const double layer = std::min(world.grass_height / cosine, 3.0);  // the ray's path through the blades
    const double free_path = -std::log(1 - draw(ray_index, kGrass)) / world.grass_extinction;
    if (free_path < layer) {
      r.distance -= layer - free_path;
      r.cos_incidence = kLeafCosine;
      r.reflectivity *= static_cast<float>(kLeafFillMin + (1 - kLeafFillMin) * draw(ray_index, kLeafFill));
    }
    return r;
  }
  if (hit.moving || !hit.front_facing) return r;
  const Eigen::Vector3d point = (ray.origin + ray.direction * hit.distance).cast<double>();
  const SurfaceDetail detail = town->surfaceDetail(hit.surface, point, hit.normal.cast<double>(), hit.reflectivity);
  r.distance -= std::clamp(detail.offset / std::max(cosine, 0.1f), -1.0, 1.0);
  r.reflectivity = detail.reflectivity;
  return r;
}

bool Simulation::Impl::hitsOwnBody(const Eigen::Vector3f& local_direction, float emitter_height) const {
  const double height = lidar.vehicle_body_height;
  const Eigen::Vector3d o = mount * Eigen::Vector3d(0, 0, emitter_height);
  if (lidar.vehicle_body_length <= 0 || lidar.vehicle_body_width <= 0 || o.z() <= height) return false;
  // From above, a ray meets the box first on its top face, or not at all.
  const Eigen::Vector3d d = mount.linear() * local_direction.cast<double>();
  if (d.z() >= 0) return false;
  const double t = (height - o.z()) / d.z();
  return std::abs(o.x() + t * d.x()) <= 0.5 * lidar.vehicle_body_length &&
         std::abs(o.y() + t * d.y()) <= 0.5 * lidar.vehicle_body_width;
}

bool Simulation::Impl::mayHitOwnBody(double elevation, float emitter_height) const {
  const double height = lidar.vehicle_body_height;
  const Eigen::Vector3d o = mount * Eigen::Vector3d(0, 0, emitter_height);
  if (lidar.vehicle_body_length <= 0 || lidar.vehicle_body_width <= 0 || o.z() <= height) return false;
  // A ray that descends by less than the drop to the box over the farthest reach of its
  // top face passes above it. The steepest descent of this laser over all azimuths:
  const Eigen::Matrix3d& r = mount.linear();
  const double steepest = std::cos(elevation) * std::hypot(r(2, 0), r(2, 1)) - r(2, 2) * std::sin(elevation);
  const double drop = o.z() - height,
               reach = o.head<2>().norm() + 0.5 * std::hypot(lidar.vehicle_body_length, lidar.vehicle_body_width);
  return steepest >= drop / std::hypot(drop, reach);
}

void Simulation::Impl::castSweep(std::size_t frame, double t_end, double step, const RayDraws& draw,
                                 std::vector<Return>& returns, std::vector<float>& azimuths) const {
  const int channels = lidar.channels, columns = lidar.raysPerChannel();
  const double t_begin = t_end - step;
  // Traffic moves linearly across the step (motion blur by ray time).
  const TriangleMesh cars_begin = trafficMesh(t_begin);
  const std::unique_ptr<RayCaster::Moving> moving = caster->moving(cars_begin, trafficMesh(t_end).vertices);
  const float range = static_cast<float>(lidar.range);
  const bool sweep_motion = config.sweep_motion;
  // Blocks of 16 columns are cast together, laser by laser: a packet is one laser's 16
  // neighbouring rays (far more coherent than a column's fan), and the few rays that
  // go on through vegetation fill whole packets. The blocks are fixed: Embree may
  // decide a ray that grazes an edge differently in another packet, and the bytes must
  // not depend on the thread count.
  constexpr int kBlockColumns = 16;
  const int blocks = (columns + kBlockColumns - 1) / kBlockColumns;
  tbb::parallel_for(0, blocks, [&](int b) {
    const int begin = b * kBlockColumns, end = std::min(columns, begin + kBlockColumns);
    const int width = end - begin;
    std::vector<Ray> rays(static_cast<std::size_t>(width) * channels);
    std::vector<Hit> hits(rays.size());
    std::vector<std::size_t> ray_ids(rays.size());
    VegetationScratch vegetation;
    for (int c = begin; c != end; ++c) {
      // All lasers of a column fire together, at this column's time (and a spinning
      // head's azimuth).
      const double t = t_begin + step * c / columns;
      const Pose sensor = vehiclePose(sweep_motion ? t : t_end) * mount;
      const double phase = std::fmod(lidar.rotation_frequency * lidar.horizontal_fov * t, lidar.horizontal_fov);
      const double azimuth = (phase - 0.5 * lidar.horizontal_fov) * kRadiansPerDegree;
      azimuths[c] = static_cast<float>(azimuth);
      const float cos_azimuth = static_cast<float>(std::cos(azimuth)),
                  sin_azimuth = static_cast<float>(std::sin(azimuth));
      const Eigen::Matrix3f rotation = sensor.linear().cast<float>();
      const Eigen::Vector3f origin = sensor.translation().cast<float>();
      for (int i = 0; i < channels; ++i) {
        // The laser fires along its true direction, the nominal one plus its calibration
        // error. CARLA's azimuth turns towards its +y (right); ours is y left, hence -sin.
        Eigen::Vector3f local;
        if (lidar.rosette()) {
          const std::pair<double, double> nominal = lidar.rosetteDirection(i, t);
          local = directionOf((nominal.first + calibration[i].azimuth) * kRadiansPerDegree,
                              (nominal.second + calibration[i].elevation) * kRadiansPerDegree);
        } else {
          const float ca = cos_azimuth * cos_azimuth_error[i] - sin_azimuth * sin_azimuth_error[i];
          const float sa = -(sin_azimuth * cos_azimuth_error[i] + cos_azimuth * sin_azimuth_error[i]);
          local = {cos_true_elevation[i] * ca, cos_true_elevation[i] * sa, sin_true_elevation[i]};
        }
        const std::size_t ray = static_cast<std::size_t>(c) * channels + i,
                          k = static_cast<std::size_t>(i) * width + (c - begin);
        ray_ids[k] = ray;
        Ray& r = rays[k];
        r.origin = origin + rotation.col(2) * emitter_heights[i];
        r.direction = rotation * local;
        r.max_distance = range;
        r.time = sweep_motion ? static_cast<float>(c) / columns : 1.0f;
        r.active = rayActive(frame, ray) && !(may_hit_body[i] && hitsOwnBody(local, emitter_heights[i]));
      }
    }
    caster->intersect(rays.data(), hits.data(), rays.size(), moving.get());
    throughVegetation(rays, hits, ray_ids, draw, moving.get(), vegetation);
    // In the sweep's order, so that the returns are written one after the other.
    for (int c = begin; c != end; ++c)
      for (int i = 0; i < channels; ++i) {
        const std::size_t k = static_cast<std::size_t>(i) * width + (c - begin);
        const Hit& hit = hits[k];
        if (!hit.valid()) continue;
        const std::size_t ray = ray_ids[k];
        returns[ray] = onSurface(rays[k], hit, ray, draw);
        // Relief below the surface can carry a return past the sensor's range.
        if (returns[ray].distance > range) returns[ray].valid = false;
      }
  });
}

// A footprint wider than the gap between two columns straddles a depth edge with
// probability footprint / spacing; its range (and intensity) is then a blend of both
// surfaces, weighted by the share of the footprint on each.
void Simulation::Impl::mixPixels(const RayDraws& draw, std::vector<Return>& returns) const {
  const int channels = lidar.channels, columns = lidar.raysPerChannel();
  if (lidar.mixed_pixel_max_gap <= 0 || lidar.beam_divergence <= 0 || columns <= 1) return;
  const double spacing = lidar.raySpacing();
  const double straddle = std::min(1.0, 1e-3 * lidar.beam_divergence / spacing);
  // The blends are decided on the returns as cast, block by block of columns, and
  // applied after all are decided (a few percent of the rays are mixed).
  struct Blend {
    std::size_t ray;
    double distance;
    float reflectivity;
  };
  constexpr int kBlockColumns = 64;
  std::vector<std::vector<Blend>> blends((columns + kBlockColumns - 1) / kBlockColumns);
  tbb::parallel_for(0, static_cast<int>(blends.size()), [&](int b) {
    const int begin = b * kBlockColumns, end = std::min(columns, begin + kBlockColumns);
    for (int c = begin; c != end; ++c)
      for (int i = 0; i < channels; ++i) {
        const std::size_t ray = static_cast<std::size_t>(c) * channels + i;
        const Return& cast = returns[ray];
        if (!cast.valid) continue;
        auto edgeTo = [&](int column) {
          if (column < 0 || column >= columns) return false;
          const Return& other = returns[static_cast<std::size_t>(column) * channels + i];
          const double gap = std::abs(other.distance - cast.distance);
          return other.valid && gap > kMinDepthEdge && gap <= lidar.mixed_pixel_max_gap;
        };
        const bool left = edgeTo(c - 1), right = edgeTo(c + 1);
        if (!left && !right) continue;
        // The footprint reaches towards one side or the other.
        const int neighbour_column = draw(ray, kMixedSide) < 0.5 ? c - 1 : c + 1;
        if (!(neighbour_column < c ? left : right) || draw(ray, kMixedStraddle) >= straddle) continue;
        const Return& other = returns[static_cast<std::size_t>(neighbour_column) * channels + i];
        const double share = 0.5 * draw(ray, kMixedShare);  // of the footprint on the other surface
        blends[b].push_back({ray, cast.distance + share * (other.distance - cast.distance),
                             static_cast<float>(cast.reflectivity + share * (other.reflectivity - cast.reflectivity))});
      }
  });
  for (const std::vector<Blend>& block : blends)
    for (const Blend& blend : block) {
      returns[blend.ray].distance = blend.distance;
      returns[blend.ray].reflectivity = blend.reflectivity;
    }
}

PointCloud Simulation::Impl::readOut(double t_end, double step, const RayDraws& draw,
                                     const std::vector<Return>& returns, const std::vector<float>& azimuths) const {
  const int channels = lidar.channels, columns = lidar.raysPerChannel();
  const double t_begin = t_end - step;
  struct Sample {
    Eigen::Vector3f point;
    float intensity;
    bool kept;
  };
  // Laser-major (laser * columns + column), the order the cloud is written in.
  std::vector<Sample> samples(returns.size());
  const double noise = lidar.noise_stddev;
  const double limit = lidar.dropoff_intensity_limit, zero = lidar.dropoff_zero_intensity;
  const double footprint = 1e-3 * lidar.beam_divergence;
  tbb::parallel_for(tbb::blocked_range<int>(0, columns, 64), [&](const tbb::blocked_range<int>& block) {
    for (int c = block.begin(); c != block.end(); ++c) {
      const float ca = std::cos(azimuths[c]), sa = -std::sin(azimuths[c]);
      for (int i = 0; i < channels; ++i) {
        const std::size_t ray = static_cast<std::size_t>(c) * channels + i;
        Sample& s = samples[static_cast<std::size_t>(i) * columns + c];
        s.kept = false;
        const Return& r = returns[ray];
        if (!r.valid) continue;
        const std::uint64_t key = draw.key(ray);
        const double detected = detectionProbability(lidar, r);
        if (detected < 1 && RayDraws::from(key, kDetection) >= detected) continue;
        double intensity = std::exp(-lidar.atmosphere_attenuation_rate * r.distance);
        if (lidar.intensity_model != IntensityModel::Carla)
          intensity = std::min(1.0, intensity * r.reflectivity * incidenceTerm(lidar, r.cos_incidence));
        if (intensity <= limit) {
          // CARLA: keep with probability alpha * I + beta (alpha = zero / limit, beta = 1 - zero).
          const double keep = limit > 0 ? zero / limit * intensity + (1 - zero) : 1 - zero;
          if (RayDraws::from(key, kIntensityDrop) >= keep) continue;
        }
        double distance = r.distance + calibration[i].range;
        // The footprint (d * divergence across) spreads the range over d * divergence
        // * tan(incidence) on a tilted surface: its RMS adds to the ranging noise.
        const double tangent = std::sqrt(std::max(0.0, 1.0 - double(r.cos_incidence) * r.cos_incidence)) /
                               std::max(0.05, double(r.cos_incidence));
        const double spread = 0.25 * footprint * r.distance * tangent;
        const double sigma = std::sqrt(noise * noise + spread * spread);
        if (sigma > 0) distance += sigma * normalQuantile(RayDraws::from(key, kNoiseA));
        // The point is computed with the nominal direction: what the sensor believes.
        Eigen::Vector3f nominal(cos_elevation[i] * ca, cos_elevation[i] * sa, sin_elevation[i]);
        if (lidar.rosette()) {
          const std::pair<double, double> angles = lidar.rosetteDirection(i, t_begin + step * c / columns);
          nominal = directionOf(angles.first * kRadiansPerDegree, angles.second * kRadiansPerDegree);
        }
        s.point = nominal * static_cast<float>(distance);
        s.point.z() += emitter_heights[i];
        s.intensity = static_cast<float>(intensity);
        s.kept = true;
      }
    }
  });

  // CARLA's order: laser by laser, each in firing order. Each laser's points go to
  // their place in the cloud in parallel, after the lasers before it.
  const bool sweep_motion = config.sweep_motion;
  std::vector<std::size_t> first_point(static_cast<std::size_t>(channels) + 1, 0);
  tbb::parallel_for(0, channels, [&](int i) {
    const Sample* row = samples.data() + static_cast<std::size_t>(i) * columns;
    first_point[i + 1] =
        static_cast<std::size_t>(std::count_if(row, row + columns, [](const Sample& s) { return s.kept; }));
  });
  for (int i = 0; i < channels; ++i) first_point[i + 1] += first_point[i];
  PointCloud cloud;
  cloud.points.resize(first_point.back());
  cloud.intensity.resize(first_point.back());
  if (sweep_motion) cloud.time.resize(first_point.back());
  tbb::parallel_for(0, channels, [&](int i) {
    const Sample* row = samples.data() + static_cast<std::size_t>(i) * columns;
    std::size_t p = first_point[i];
    for (int c = 0; c < columns; ++c) {
      if (!row[c].kept) continue;
      cloud.points[p] = row[c].point;
      cloud.intensity[p] = row[c].intensity;
      if (sweep_motion) cloud.time[p] = static_cast<float>(t_begin + step * c / columns - t_end);
      ++p;
    }
  });
  return cloud;
}

// A sweep in three stages over all rays (ray index = column * channels + laser): what
// each ray hits, mixed pixels at depth edges, and what the sensor reports of each return.
PointCloud Simulation::scan(std::size_t frame) const {
  const Impl& m = *impl_;
  const double t_end = frameTimestamp(frame), step = m.lidar.stepSeconds();
  const RayDraws draw{hashKey(m.config.trafficSeed() ^ kSensor, frame, 0x726179)};
  std::vector<Return> returns(m.lidar.raysPerFrame());
  std::vector<float> azimuths(m.lidar.raysPerChannel());
  m.castSweep(frame, t_end, step, draw, returns, azimuths);
  m.mixPixels(draw, returns);
  return m.readOut(t_end, step, draw, returns, azimuths);
}

namespace {

std::string trafficLines(const Simulation& sim, std::size_t frame) {
  std::string lines;
  const double stamp = sim.frameTimestamp(frame);
  const std::vector<TrafficCar> cars = sim.traffic(stamp);
  for (std::size_t c = 0; c < cars.size(); ++c) {
    const Eigen::Vector3d p = cars[c].pose.translation(), size = cars[c].size;
    const RollPitchYaw rpy = rpyFromRotation(cars[c].pose.linear());
    char line[256];
    std::snprintf(line, sizeof line, "%zu %.6f %zu %.4f %.4f %.4f %.4f %.4f %.4f %.3f %.3f %.3f\n", frame, stamp, c,
                  p.x(), p.y(), p.z(), rpy.roll / kRadiansPerDegree, rpy.pitch / kRadiansPerDegree,
                  rpy.yaw / kRadiansPerDegree, size.x(), size.y(), size.z());
    lines += line;
  }
  return lines;
}

std::string frameName(std::size_t frame, const char* extension) {
  char name[32];
  std::snprintf(name, sizeof name, "%06zu%s", frame, extension);
  return name;
}

nlohmann::json describe(const Simulation& sim, const SimulationSummary& summary) {
  const SimulationConfig& c = sim.config();
  const LidarConfig& l = sim.sensor();
  nlohmann::json lidar = {{"preset", l.preset},
                          {"intensity_model", intensityModelName(l.intensity_model)},
                          {"rays_per_channel_and_step", l.raysPerChannel()},
                          {"rays_per_frame", l.raysPerFrame()},
                          {"steps_per_frame", l.stepsPerFrame()},
                          {"beam_elevations_deg", l.channelElevations()},
                          {"mount",
                           {{"x", l.mount.x},
                            {"y", l.mount.y},
                            {"z", l.mount.z},
                            {"roll", l.mount.roll},
                            {"pitch", l.mount.pitch},
                            {"yaw", l.mount.yaw}}}};
  for (const LidarParameter& p : lidarParameters()) lidar[p.name] = p.get(l);
  lidar["channels"] = l.channels;
  const Town& town = sim.town();
  return {
      {"generator", "lidarloc simulate"},
      {"lidarloc_version", kVersion},
      {"layout", "carla"},
      {"town",
       {{"name", town.name()},
        {"file", town.sourceFile().filename().string()},
        {"path", fs::absolute(town.sourceFile()).lexically_normal().string()},
        {"layout_seed", town.layoutSeed()},
        {"ideal", town.ideal()},
        {"surface_models",
         {{"road_crown", town.surfaceModels().road_crown},
          {"road_roughness_m", town.surfaceModels().road_roughness},
          {"paving_roughness_m", town.surfaceModels().paving_roughness},
          {"grass_height_m", town.surfaceModels().grass_height},
          {"grass_extinction_per_m", town.surfaceModels().grass_extinction},
          {"crown_extinction_per_m", town.surfaceModels().crown_extinction},
          {"hedge_extinction_per_m", town.surfaceModels().hedge_extinction},
          {"window_recess_m", town.surfaceModels().window_recess},
          {"ledge_depth_m", town.surfaceModels().ledge_depth},
          {"door_recess_m", town.surfaceModels().door_recess},
          {"balcony_rate", town.surfaceModels().balcony_rate},
          {"lane_paint_reflectivity", town.surfaceModels().lane_paint_reflectivity},
          {"clutter_spacing_m", town.surfaceModels().clutter_spacing},
          {"fence_rate", town.surfaceModels().fence_rate},
          {"licence_plates", town.surfaceModels().licence_plates}}},
        {"file_fnv1a64", townSourceHash(town)},
        {"triangles", town.mesh().triangleCount()}}},
      {"seed", c.seed},
      {"traffic_seed", c.trafficSeed()},
      {"traffic_cars", sim.traffic(0).size()},
      {"sweep_motion", c.sweep_motion},
      {"ideal", c.ideal},
      {"frames", summary.frames},
      {"frame_period_s", l.framePeriod()},
      {"duration_s", summary.duration},
      {"route",
       {{"planned_length_m", sim.egoRouteLength()},
        {"driven_length_m", summary.driven_length},
        {"ends_at_route_end", c.route_length.has_value()},
        {"kind", c.loop_columns > 0 ? "loop" : "random"},
        {"loop_blocks", {c.loop_columns, c.loop_rows}}}},
      {"lidar", lidar},
      {"ply_format", c.format == PlyFormat::Ascii ? "ascii" : "binary_little_endian"},
      {"points",
       {{"total", summary.points_total}, {"per_frame_min", summary.points_min}, {"per_frame_max", summary.points_max}}},
      {"conventions",
       {{"world",
         "CARLA/Unreal: left-handed, x forward (east), y right (south), z up, metres; lidarloc's "
         "right-handed world is this with y mirrored"},
        {"actortransforms",
         "line 1 timestamp (s), line 2 vehicle 'x y z roll pitch yaw' (CARLA world, degrees) at "
         "the frame timestamp; vehicle origin on the ground under its centre"},
        {"relative_transform", "sensor mount on the vehicle, 'x y z roll pitch yaw', CARLA convention"},
        {"ground_truth", "sensor pose = vehicle pose * relative_transform, at the frame timestamp"},
        {"pointclouds", c.sweep_motion
                            ? "x y z in CARLA's left-handed sensor frame (y right); each point in the sensor frame of "
                              "its own time (the vehicle moves during the sweep: no motion compensation)"
                            : "x y z in CARLA's left-handed sensor frame (y right); the whole frame cast from the "
                              "sensor pose at its timestamp, as CARLA does"},
        {"time", c.sweep_motion ? "per-point seconds relative to the frame timestamp, in [-1/fps, 0); the sweep "
                                  "ends at the timestamp"
                                : "none (the frame is cast from one pose)"},
        {"intensity", l.intensity_model == IntensityModel::Carla
                          ? "exp(-atmosphere_attenuation_rate * distance), as CARLA"
                      : l.intensity_model == IntensityModel::Reflectivity
                          ? "exp(-atmosphere_attenuation_rate * distance) * surface reflectivity * |cos incidence|, "
                            "at most 1"
                          : "exp(-atmosphere_attenuation_rate * distance) * surface reflectivity * (1 - w + w |cos "
                            "incidence|), w = intensity_incidence_weight, at most 1"},
        {"order", "CARLA's: laser by laser (top first), each in firing order"},
        {"traffic", std::string(kTrafficFile) +
                        ": every traffic car at every frame's timestamp, 'frame timestamp car x y z roll pitch yaw "
                        "length width height' (s, m, degrees) in lidarloc's right-handed world frame (CARLA's with "
                        "y mirrored), origin on the ground under the car's centre"}}},
  };
}

}  // namespace

std::string townSourceHash(const Town& town) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(town.sourceHash()));
  return buf;
}

std::optional<std::vector<RecordedTrafficCar>> readRecordedTraffic(const fs::path& recording_dir) {
  const fs::path file = recording_dir / kTrafficFile;
  if (!fs::exists(file)) return std::nullopt;
  constexpr std::size_t kMaxBytes = std::size_t{1} << 30;
  std::vector<RecordedTrafficCar> cars;
  forEachDataLine(file, kMaxBytes, "traffic file", [&](const std::string& line, std::size_t) {
    const std::vector<double> v =
        parseNumbers(line, 12, "frame timestamp car x y z roll pitch yaw length width height");
    if (v[0] < 0 || v[2] < 0 || v[9] <= 0 || v[10] <= 0 || v[11] <= 0)
      throw std::invalid_argument("a negative frame or car number, or a size that is not positive");
    RecordedTrafficCar car;
    car.frame = static_cast<std::size_t>(v[0]);
    car.timestamp = v[1];
    car.car = static_cast<int>(v[2]);
    car.state.pose =
        makePose(Eigen::Vector3d(v[3], v[4], v[5]),
                 RollPitchYaw{v[6] * kRadiansPerDegree, v[7] * kRadiansPerDegree, v[8] * kRadiansPerDegree});
    car.state.size = Eigen::Vector3d(v[9], v[10], v[11]);
    cars.push_back(car);
  });
  return cars;
}

std::optional<RecordedTown> readRecordedTown(const fs::path& recording_dir) {
  const fs::path file = recording_dir / "recording.json";
  if (!fs::exists(file)) return std::nullopt;
  const nlohmann::json json = readJsonFile(file);
  if (!json.is_object() || !json.contains("town") || !json["town"].is_object()) return std::nullopt;
  const nlohmann::json& town = json["town"];
  if (!town.contains("name") || !town["name"].is_string()) throw InputError(file, "\"town\" has no \"name\" string");
  RecordedTown recorded;
  recorded.name = town["name"].get<std::string>();
  // The scene file where it was when it is still there (a town of the user's own), else
  // the built-in town of that name (a recording made on another machine).
  const bool file_there = town.contains("path") && town["path"].is_string() &&
                          fs::is_regular_file(fs::path(town["path"].get<std::string>()));
  recorded.town = file_there ? town["path"].get<std::string>() : recorded.name;
  if (town.contains("layout_seed") && town["layout_seed"].is_number_unsigned())
    recorded.layout_seed = town["layout_seed"].get<std::uint64_t>();
  if (town.contains("file_fnv1a64") && town["file_fnv1a64"].is_string())
    recorded.source_hash = town["file_fnv1a64"].get<std::string>();
  if (town.contains("ideal") && town["ideal"].is_boolean()) recorded.ideal = town["ideal"].get<bool>();
  return recorded;
}

SimulationSummary simulate(const SimulationConfig& config, const fs::path& out_dir, const OutputPolicy& policy) {
  validate(config.lidar);              // before the town takes its time to generate
  checkOutputTarget(out_dir, policy);  // before minutes of town and route planning
  auto town = std::make_shared<const Town>(loadTown(config.town, config.town_seed, config.ideal));
  const Simulation sim(town, config);
  AtomicDirectory out(out_dir, policy);
  const fs::path clouds = out.path() / "pointclouds", transforms = out.path() / "actortransforms";
  fs::create_directories(clouds);
  fs::create_directories(transforms);
  writeCarlaRelativeTransform(out.path() / "relative_transform.txt", config.lidar.mount);

  SimulationSummary summary;
  summary.frames = sim.frameCount();
  summary.points_min = SIZE_MAX;
  std::string traffic = "# frame timestamp car x y z roll pitch yaw length width height\n";
  Progress progress("simulating " + town->name() + " (" + config.lidar.preset + ")", sim.frameCount());
  // Scan frame k + 1 while frame k is written.
  std::future<void> writing;
  for (std::size_t k = 0; k < sim.frameCount(); ++k) {
    throwIfInterrupted();
    PointCloud cloud = sim.scan(k);
    if (writing.valid()) writing.get();
    summary.points_total += cloud.size();
    summary.points_min = std::min(summary.points_min, cloud.size());
    summary.points_max = std::max(summary.points_max, cloud.size());
    summary.rays_cast += sim.raysCast(k);
    const double stamp = sim.frameTimestamp(k);
    writeCarlaActorTransform(transforms / frameName(k, ".txt"), {stamp, carlaFromPose(sim.vehiclePose(stamp))});
    traffic += trafficLines(sim, k);
    writing = std::async(std::launch::async, [&clouds, k, format = config.format, cloud = std::move(cloud)]() mutable {
      for (auto& p : cloud.points) p = mirrorY(p);  // CARLA's left-handed sensor frame
      writePly(clouds / frameName(k, ".ply"), cloud, format);
    });
    progress.advance();
  }
  if (writing.valid()) writing.get();
  summary.duration = sim.frameTimestamp(sim.frameCount() - 1);
  summary.driven_length = sim.egoDistance(summary.duration);
  progress.finish();
  writeFileAtomically(out.path() / kTrafficFile, traffic);
  writeFileAtomically(out.path() / "recording.json", dumpJson(describe(sim, summary)));
  out.commit();
  summary.wall_seconds = progress.elapsedSeconds();
  return summary;
}

}  // namespace lidarloc::sim
