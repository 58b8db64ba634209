#include "pipeline/localization/map_accuracy.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>

#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/geometry/voxel_key.h"
#include "pipeline/registration/odometry/voxel_index.h"
#include "pipeline/simulation/random.h"
#include "pipeline/simulation/raycaster.h"

namespace lidarloc {
namespace {

constexpr float kVegetationReach = 30.0f;  // [m] higher than any crown

// Points in cubic cells, for nearest-point and radius queries.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3f>& points, double cell)
      : points_(points), cell_(cell), inverse_(static_cast<float>(1.0 / cell)) {
    std::vector<std::pair<VoxelKey, std::uint32_t>> keyed(points.size());
    for (std::uint32_t i = 0; i < points.size(); ++i) keyed[i] = {keyOf(points[i], inverse_), i};
    std::sort(keyed.begin(), keyed.end());
    order_.reserve(keyed.size());
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      if (i == 0 || keyed[i].first != keyed[i - 1].first) {
        index_.findOrInsert(keyed[i].first, static_cast<std::uint32_t>(starts_.size()));
        starts_.push_back(static_cast<std::uint32_t>(i));
      }
      order_.push_back(keyed[i].second);
    }
    starts_.push_back(static_cast<std::uint32_t>(order_.size()));
  }

  // The distance to the nearest point, if one lies within max_distance.
  std::optional<float> nearest(const Eigen::Vector3f& p, double max_distance) const {
    const Eigen::Vector3i home = voxelOf(p, inverse_);
    float best2 = static_cast<float>(max_distance * max_distance);
    bool found = false;
    const int rings = static_cast<int>(std::ceil(max_distance / cell_));
    for (int r = 0; r <= rings; ++r) {
      // Cells of ring r lie at least (r - 1) cells away.
      const double reach = (r - 1) * cell_;
      if (r > 1 && reach * reach >= best2) break;
      forShell(home, r, [&](std::uint32_t i) {
        const float d2 = (points_[i] - p).squaredNorm();
        if (d2 <= best2) best2 = d2, found = true;
      });
    }
    if (!found) return std::nullopt;
    return std::sqrt(best2);
  }

  // Calls fn(index) for every point within radius of p (radius at most one cell).
  template <typename Fn>
  void withinRadius(const Eigen::Vector3f& p, double radius, Fn&& fn) const {
    const auto radius2 = static_cast<float>(radius * radius);
    const Eigen::Vector3i home = voxelOf(p, inverse_);
    for (int r = 0; r <= 1; ++r)
      forShell(home, r, [&](std::uint32_t i) {
        if ((points_[i] - p).squaredNorm() <= radius2) fn(i);
      });
  }

 private:
  template <typename Fn>
  void forShell(const Eigen::Vector3i& home, int r, Fn&& fn) const {
    for (int dx = -r; dx <= r; ++dx)
      for (int dy = -r; dy <= r; ++dy)
        for (int dz = -r; dz <= r; ++dz) {
          if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;
          const std::uint32_t cell = index_.find(packVoxel(home.x() + dx, home.y() + dy, home.z() + dz));
          if (cell == odometry::VoxelIndex::kAbsent) continue;
          for (std::uint32_t k = starts_[cell]; k < starts_[cell + 1]; ++k) fn(order_[k]);
        }
  }

  const std::vector<Eigen::Vector3f>& points_;
  double cell_;
  float inverse_;
  odometry::VoxelIndex index_;
  std::vector<std::uint32_t> starts_, order_;
};

DistanceStats statsOf(std::vector<float> values, double radius) {
  DistanceStats s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0;
  std::size_t within = 0;
  for (float v : values) sum += v, within += v <= radius;
  s.mean = sum / static_cast<double>(values.size());
  s.within_radius = static_cast<double>(within) / static_cast<double>(values.size());
  auto at = [&](double q) {
    const auto k = static_cast<std::size_t>(std::round(q * static_cast<double>(values.size() - 1)));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return static_cast<double>(values[k]);
  };
  s.median = at(0.5);
  s.p95 = at(0.95);
  s.max = *std::max_element(values.begin(), values.end());
  return s;
}

void summarize(MapAccuracy& a, const std::vector<Eigen::Vector3f>& points) {
  std::vector<float> fixed, moved;
  for (std::size_t i = 0; i < a.distance.size(); ++i) (a.moving[i] ? moved : fixed).push_back(a.distance[i]);
  a.beyond = static_cast<std::size_t>(std::count_if(
      fixed.begin(), fixed.end(), [&](float d) { return d >= static_cast<float>(a.options.max_distance); }));
  a.static_points = statsOf(fixed, a.options.completeness_radius);
  a.moving_points = statsOf(moved, a.options.completeness_radius);

  // The worst cells from above, by the median error of their static points.
  constexpr std::size_t kMinPointsPerArea = 50;
  const double cell = a.options.area_cell;
  std::map<std::pair<long, long>, std::vector<float>> cells;
  for (std::size_t i = 0; i < a.distance.size(); ++i) {
    if (a.moving[i]) continue;
    const Eigen::Vector3f& p = points[i];
    cells[{static_cast<long>(std::floor(p.x() / cell)), static_cast<long>(std::floor(p.y() / cell))}].push_back(
        a.distance[i]);
  }
  std::vector<WorstArea> areas;
  for (auto& [key, values] : cells) {
    if (values.size() < kMinPointsPerArea) continue;
    const DistanceStats s = statsOf(std::move(values), a.options.completeness_radius);
    WorstArea w;
    w.min = Eigen::Vector2d(key.first * cell, key.second * cell);
    w.max = w.min + Eigen::Vector2d(cell, cell);
    w.points = s.count;
    w.median = s.median;
    w.p95 = s.p95;
    areas.push_back(w);
  }
  std::sort(areas.begin(), areas.end(), [](const WorstArea& x, const WorstArea& y) {
    return x.median != y.median ? x.median > y.median : x.points > y.points;
  });
  if (areas.size() > a.options.worst_areas) areas.resize(a.options.worst_areas);
  a.worst_areas = std::move(areas);
}

void checkOptions(const MapAccuracyOptions& o) {
  if (!(o.completeness_radius > 0 && o.completeness_radius <= 10))
    throw Error("the completeness radius must lie in (0, 10] m");
  if (!(o.max_distance >= o.completeness_radius && o.max_distance <= 100))
    throw Error("the largest distance must lie between the completeness radius and 100 m");
  if (!(o.view_range > 0) || !(o.lower_elevation_deg < o.upper_elevation_deg) || !(o.samples_per_square_metre > 0) ||
      !(o.area_cell > 0) || !(o.moving_margin >= 0))
    throw Error("map accuracy: a range, an elevation band, a sample density or a cell that is not valid");
}

// Whether p lies in a traffic car's box (grown by margin) at some frame.
class TrafficPaths {
 public:
  TrafficPaths(const std::vector<sim::RecordedTrafficCar>& cars, double margin) : cars_(cars), margin_(margin) {
    for (std::uint32_t c = 0; c < cars.size(); ++c) {
      const double reach = 0.5 * cars[c].state.size.head<2>().norm() + margin;
      const Eigen::Vector3d centre = cars[c].state.pose.translation();
      for (long x = cellOf(centre.x() - reach); x <= cellOf(centre.x() + reach); ++x)
        for (long y = cellOf(centre.y() - reach); y <= cellOf(centre.y() + reach); ++y) cells_[{x, y}].push_back(c);
    }
  }
  bool contains(const Eigen::Vector3f& point) const {
    const auto it = cells_.find({cellOf(point.x()), cellOf(point.y())});
    if (it == cells_.end()) return false;
    for (std::uint32_t c : it->second) {
      const sim::TrafficCar& car = cars_[c].state;
      const Eigen::Vector3d local = car.pose.inverse() * point.cast<double>();
      if (std::abs(local.x()) <= 0.5 * car.size.x() + margin_ && std::abs(local.y()) <= 0.5 * car.size.y() + margin_ &&
          local.z() >= kGroundClearance && local.z() <= car.size.z() + margin_)
        return true;
    }
    return false;
  }

 private:
  static constexpr double kCell = 5.0;  // [m]
  // [m] under a car's floor is the road, not the car.
  static constexpr double kGroundClearance = 0.1;
  static long cellOf(double v) { return static_cast<long>(std::floor(v / kCell)); }
  const std::vector<sim::RecordedTrafficCar>& cars_;
  double margin_;
  std::map<std::pair<long, long>, std::vector<std::uint32_t>> cells_;
};

// Random points on the static world near the viewpoints, about `density` per square
// metre, and whether each is visible from one of them.
struct SurfaceSamples {
  std::vector<Eigen::Vector3f> visible;
  double visible_area = 0;
};

// What the route's viewpoints see: whether a point of the town is reached unoccluded by
// a ray from one of its nearest viewpoints within range and the elevation band.
class RouteView {
 public:
  RouteView(const sim::RayCaster& caster, const std::vector<Eigen::Vector3f>& viewpoints, const MapAccuracyOptions& o)
      : caster_(caster),
        viewpoints_(viewpoints),
        column_(o.view_range),
        range2_(static_cast<float>(o.view_range * o.view_range)),
        lower_(std::sin(o.lower_elevation_deg * kRadiansPerDegree)),
        upper_(std::sin(o.upper_elevation_deg * kRadiansPerDegree)) {
    for (std::uint32_t v = 0; v < viewpoints.size(); ++v)
      columns_[{columnOf(viewpoints[v].x()), columnOf(viewpoints[v].y())}].push_back(v);
  }

  // p lies on the world mesh's triangle t; near is scratch space.
  bool sees(const Eigen::Vector3f& p, std::size_t t, std::vector<std::pair<float, std::uint32_t>>& near) const {
    near.clear();
    const long cx = columnOf(p.x()), cy = columnOf(p.y());
    for (long x = cx - 1; x <= cx + 1; ++x)
      for (long y = cy - 1; y <= cy + 1; ++y) {
        const auto it = columns_.find({x, y});
        if (it == columns_.end()) continue;
        for (std::uint32_t k : it->second) {
          const float d2 = (viewpoints_[k] - p).squaredNorm();
          if (d2 <= range2_) near.emplace_back(d2, k);
        }
      }
    const auto tried = std::min<std::size_t>(kViewpointsTried, near.size());
    std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(tried), near.end());
    for (std::size_t k = 0; k < tried; ++k) {
      const Eigen::Vector3f& eye = viewpoints_[near[k].second];
      const Eigen::Vector3f to = p - eye;
      const float distance = std::sqrt(near[k].first);
      if (!(distance > kSameSurface)) continue;
      const double sine = to.z() / distance;
      if (sine < lower_ || sine > upper_) continue;
      sim::Ray ray{eye, to / distance, distance + kSameSurface, 0.0f, true};
      sim::Hit hit;
      caster_.intersect(&ray, &hit, 1, nullptr, 1);
      if (hit.valid() && (hit.triangle == t || hit.distance >= distance - kSameSurface)) return true;
    }
    return false;
  }

 private:
  static constexpr std::size_t kViewpointsTried = 8;  // the nearest ones in range
  static constexpr float kSameSurface = 0.05f;        // [m] a ray that stops this short of the point reached it
  long columnOf(float v) const { return static_cast<long>(std::floor(v / column_)); }

  const sim::RayCaster& caster_;
  const std::vector<Eigen::Vector3f>& viewpoints_;
  double column_;  // [m] viewpoints in columns of view_range (xy), to find those in range
  float range2_;
  double lower_, upper_;  // sines of the elevation band
  std::map<std::pair<long, long>, std::vector<std::uint32_t>> columns_;
};

// Random points of triangle t, about `density` per square metre: whole samples and one
// more with the remainder's probability, unbiased by area; seeded by the triangle.
template <typename Visit>
void randomPointsOn(const sim::TriangleMesh& mesh, std::size_t t, double density, Visit&& visit) {
  constexpr std::uint64_t kSampleSeed = 0x6d61702d6576616cULL;
  const auto& tri = mesh.triangles[t];
  const Eigen::Vector3f a = mesh.vertices[tri[0]], b = mesh.vertices[tri[1]], c = mesh.vertices[tri[2]];
  const double expected = 0.5 * static_cast<double>((b - a).cross(c - a).norm()) * density;
  sim::Rng rng(kSampleSeed, t);
  auto count = static_cast<std::size_t>(expected);
  if (rng.uniform() < expected - static_cast<double>(count)) ++count;
  for (std::size_t s = 0; s < count; ++s) {
    double u = rng.uniform(), v = rng.uniform();
    if (u + v > 1) u = 1 - u, v = 1 - v;
    visit(Eigen::Vector3f(a + static_cast<float>(u) * (b - a) + static_cast<float>(v) * (c - a)));
  }
}

SurfaceSamples visibleSurfaceSamples(const sim::Town& town, const sim::RayCaster& caster,
                                     const std::vector<Eigen::Vector3f>& viewpoints, const MapAccuracyOptions& o) {
  SurfaceSamples out;
  if (viewpoints.empty()) return out;
  const sim::TriangleMesh& mesh = town.mesh();
  const RouteView view(caster, viewpoints, o);
  const std::size_t triangles = mesh.triangleCount();
  Progress progress("sampling the visible surfaces of " + town.name(), triangles, "triangles");
  constexpr std::size_t kChunk = 4096, kChunksPerUpdate = 32;
  std::vector<std::vector<Eigen::Vector3f>> parts((triangles + kChunk - 1) / kChunk);
  auto sampleChunk = [&](std::size_t chunk) {
    std::vector<std::pair<float, std::uint32_t>> near;
    for (std::size_t t = chunk * kChunk; t < std::min(triangles, (chunk + 1) * kChunk); ++t)
      randomPointsOn(mesh, t, o.samples_per_square_metre, [&](const Eigen::Vector3f& p) {
        if (view.sees(p, t, near)) parts[chunk].push_back(p);
      });
  };
  for (std::size_t first = 0; first < parts.size(); first += kChunksPerUpdate) {
    throwIfInterrupted();
    const std::size_t last = std::min(parts.size(), first + kChunksPerUpdate);
    tbb::parallel_for(first, last, sampleChunk);
    progress.advance(std::min(triangles, last * kChunk) - first * kChunk);
  }
  for (const auto& part : parts) out.visible.insert(out.visible.end(), part.begin(), part.end());
  progress.finish();
  out.visible_area = static_cast<double>(out.visible.size()) / o.samples_per_square_metre;
  return out;
}

void coverage(MapAccuracy& a, const std::vector<Eigen::Vector3f>& targets, const std::vector<Eigen::Vector3f>& points) {
  const double radius = a.options.completeness_radius;
  const PointGrid grid(points, radius);
  a.visible_samples = targets.size();
  a.covered_samples = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, targets.size()), std::size_t{0},
      [&](const tbb::blocked_range<std::size_t>& r, std::size_t n) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) n += grid.nearest(targets[i], radius).has_value();
        return n;
      },
      [](std::size_t x, std::size_t y) { return x + y; });
  a.completeness =
      targets.empty() ? 0 : static_cast<double>(a.covered_samples) / static_cast<double>(a.visible_samples);
}

// A crown or a hedge is a volume the rays stop in at random depths (the simulator's
// vegetation): a point inside one lies on the true world. Both are convex and wind
// counter-clockwise seen from outside, so a ray up from a point inside leaves through
// a back face of its volume (a trunk inside a crown is no surface to be near).
bool insideVegetation(const sim::Town& town, const sim::RayCaster& caster, const Eigen::Vector3f& p) {
  const sim::SurfaceModels& models = town.surfaceModels();
  sim::Ray up{p, Eigen::Vector3f::UnitZ(), kVegetationReach, 0.0f, true};
  sim::Hit hit;
  caster.intersect(&up, &hit, 1, nullptr, 1);
  if (!hit.valid() || hit.front_facing) return false;
  return (hit.surface == sim::Surface::TreeCrown && models.crown_extinction > 0) ||
         (hit.surface == sim::Surface::Hedge && models.hedge_extinction > 0);
}

// The rigid motion that puts the map best on the town's solid surfaces: point-to-plane
// ICP against the closest points of the mesh, over up to kAlignSamples map points,
// pairs farther than kAlignReach left out (moving objects, what the map invented).
Pose alignToTown(const std::vector<Eigen::Vector3f>& points, const sim::Town& town, const sim::RayCaster& caster) {
  constexpr std::size_t kAlignSamples = 200000;
  constexpr float kAlignReach = 0.5f;  // [m]
  constexpr int kMaxIterations = 50;
  const sim::TriangleMesh& mesh = town.mesh();
  const std::size_t step = std::max<std::size_t>(1, points.size() / kAlignSamples);
  Pose transform = Pose::Identity();
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    using System = std::pair<Eigen::Matrix<double, 6, 6>, Eigen::Matrix<double, 6, 1>>;
    const System zero{Eigen::Matrix<double, 6, 6>::Zero(), Eigen::Matrix<double, 6, 1>::Zero()};
    const Eigen::Isometry3f current = transform.cast<float>();
    const System system = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, points.size() / step), zero,
        [&](const tbb::blocked_range<std::size_t>& r, System sum) {
          for (std::size_t k = r.begin(); k != r.end(); ++k) {
            const Eigen::Vector3f p = current * points[k * step];
            const sim::SurfacePoint closest = caster.closestPoint(p, kAlignReach);
            if (!closest.valid()) continue;
            const sim::Surface surface = mesh.surface[closest.triangle];
            if (surface == sim::Surface::TreeCrown || surface == sim::Surface::Hedge) continue;
            const auto& t = mesh.triangles[closest.triangle];
            const Eigen::Vector3d n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                          .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                                          .cast<double>()
                                          .normalized();
            Eigen::Matrix<double, 6, 1> j;
            j << p.cast<double>().cross(n), n;
            const double residual = n.dot((p - closest.point).cast<double>());
            sum.first.noalias() += j * j.transpose();
            sum.second.noalias() -= j * residual;
          }
          return sum;
        },
        [](System x, const System& y) {
          x.first += y.first, x.second += y.second;
          return x;
        });
    if (system.first.trace() == 0) break;
    const Eigen::Matrix<double, 6, 1> delta = system.first.ldlt().solve(system.second);
    Pose step_pose = Pose::Identity();
    const double angle = delta.head<3>().norm();
    if (angle > 0) step_pose.linear() = Eigen::AngleAxisd(angle, delta.head<3>() / angle).toRotationMatrix();
    step_pose.translation() = delta.tail<3>();
    transform = step_pose * transform;
    if (delta.head<3>().norm() < 1e-7 && delta.tail<3>().norm() < 1e-5) break;
  }
  return transform;
}

// Each point's distance to the town's static surfaces, the moving objects apart, and
// the summary (accuracy's half of mapAccuracyInTown).
void distancesInTown(MapAccuracy& a, const std::vector<Eigen::Vector3f>& points, const sim::Town& town,
                     const sim::RayCaster& caster, const std::vector<sim::RecordedTrafficCar>* traffic) {
  const MapAccuracyOptions& options = a.options;
  const std::size_t n = points.size();
  a.against = "town " + town.name();
  a.distance.assign(n, 0);
  a.moving.assign(n, 0);
  a.moving_known = traffic != nullptr;
  const bool vegetation_volumes =
      town.surfaceModels().crown_extinction > 0 || town.surfaceModels().hedge_extinction > 0;
  std::optional<TrafficPaths> paths;
  if (traffic) paths.emplace(*traffic, options.moving_margin);
  Progress progress("distances of " + std::to_string(n) + " map points to " + town.name(), n, "points");
  constexpr std::size_t kChunk = 65536;
  for (std::size_t begin = 0; begin < n; begin += kChunk) {
    throwIfInterrupted();
    const std::size_t end = std::min(n, begin + kChunk);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const Eigen::Vector3f& p = points[i];
        const sim::SurfacePoint closest = caster.closestPoint(p, static_cast<float>(options.max_distance));
        a.distance[i] = !closest.valid() ? static_cast<float>(options.max_distance) : closest.distance;
        if (vegetation_volumes && a.distance[i] > 0 && insideVegetation(town, caster, p)) a.distance[i] = 0;
        // Where traffic drove and off the static world: a moving object left in the map.
        a.moving[i] = paths && a.distance[i] > options.completeness_radius && paths->contains(p);
      }
    });
    progress.advance(end - begin);
  }
  progress.finish();
  summarize(a, points);
}

std::string metres(double v) {
  char text[32];
  std::snprintf(text, sizeof text, v < 0.1 ? "%.1f cm" : "%.3f m", v < 0.1 ? 100 * v : v);
  return text;
}

}  // namespace

std::vector<Eigen::Vector3f> viewpointsAlong(const std::vector<Eigen::Vector3d>& positions, double spacing) {
  std::vector<Eigen::Vector3f> out;
  for (const Eigen::Vector3d& p : positions)
    if (out.empty() || (p.cast<float>() - out.back()).norm() >= spacing) out.push_back(p.cast<float>());
  return out;
}

MapAccuracy mapAccuracyInTown(const PriorMap& map, const sim::Town& town,
                              const std::vector<Eigen::Vector3f>& viewpoints,
                              const std::vector<sim::RecordedTrafficCar>* traffic, const MapAccuracyOptions& options) {
  checkOptions(options);
  if (map.cloud.empty()) throw Error("the map has no points to evaluate");
  const sim::RayCaster caster(town.mesh());
  MapAccuracy a;
  a.options = options;
  a.viewpoints = viewpoints.size();
  std::vector<Eigen::Vector3f> aligned;
  if (options.align) {
    a.alignment = alignToTown(map.cloud.points, town, caster);
    const Eigen::Isometry3f to = a.alignment->cast<float>();
    aligned.reserve(map.cloud.size());
    for (const Eigen::Vector3f& p : map.cloud.points) aligned.push_back(to * p);
  }
  const std::vector<Eigen::Vector3f>& points = options.align ? aligned : map.cloud.points;
  distancesInTown(a, points, town, caster, traffic);
  const SurfaceSamples samples = visibleSurfaceSamples(town, caster, viewpoints, options);
  coverage(a, samples.visible, points);
  a.visible_area = samples.visible_area;
  return a;
}

MapAccuracy pointAccuracyInTown(const std::vector<Eigen::Vector3f>& points, const sim::Town& town,
                                const std::vector<sim::RecordedTrafficCar>* traffic,
                                const MapAccuracyOptions& options) {
  checkOptions(options);
  if (points.empty()) throw Error("the map has no points to evaluate");
  MapAccuracy a;
  a.options = options;
  a.options.align = false;
  distancesInTown(a, points, town, sim::RayCaster(town.mesh()), traffic);
  return a;
}

MapAccuracy mapAccuracyAgainstReference(const PriorMap& map, const PriorMap& reference,
                                        const MapAccuracyOptions& options) {
  checkOptions(options);
  if (map.cloud.empty()) throw Error("the map has no points to evaluate");
  if (reference.cloud.empty()) throw Error("the reference map has no points");
  MapAccuracy a;
  a.options = options;
  a.against = "reference map " + reference.folder.string();
  const std::size_t n = map.cloud.size();
  a.distance.assign(n, 0);
  a.moving.assign(n, 0);
  // The reference's surface near a point: the plane of its points within 1.5 voxels
  // where they form one, else its nearest point (a voxel map's points are its voxels'
  // centroids, so a plane, not the nearest centroid, is where its surface is).
  const double radius = 1.5 * std::max(reference.resolution, options.completeness_radius);
  const PointGrid grid(reference.cloud.points, radius);
  constexpr std::size_t kMinPlanePoints = 4;
  constexpr double kMaxPlanarityRatio = 0.1;  // smallest eigenvalue against the middle one
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<std::uint32_t> near;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Eigen::Vector3f& p = map.cloud.points[i];
      const std::optional<float> nearest = grid.nearest(p, options.max_distance);
      float distance = nearest.value_or(static_cast<float>(options.max_distance));
      near.clear();
      if (nearest) grid.withinRadius(p, radius, [&](std::uint32_t k) { near.push_back(k); });
      if (near.size() >= kMinPlanePoints) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (std::uint32_t k : near) mean += reference.cloud.points[k].cast<double>();
        mean /= static_cast<double>(near.size());
        Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
        for (std::uint32_t k : near) {
          const Eigen::Vector3d d = reference.cloud.points[k].cast<double>() - mean;
          covariance += d * d.transpose();
        }
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
        eigen.computeDirect(covariance);
        if (eigen.eigenvalues()(0) <= kMaxPlanarityRatio * eigen.eigenvalues()(1))
          distance = std::min(distance,
                              static_cast<float>(std::abs(eigen.eigenvectors().col(0).dot(p.cast<double>() - mean))));
      }
      a.distance[i] = distance;
    }
  });
  summarize(a, map.cloud.points);
  coverage(a, reference.cloud.points, map.cloud.points);
  return a;
}

nlohmann::json mapAccuracyJson(const MapAccuracy& a, const PriorMap& map) {
  auto stats = [](const DistanceStats& s) {
    return nlohmann::json{{"points", s.count}, {"mean_m", s.mean}, {"median_m", s.median},
                          {"p95_m", s.p95},    {"max_m", s.max},   {"share_within_radius", s.within_radius}};
  };
  nlohmann::json worst = nlohmann::json::array();
  for (const WorstArea& w : a.worst_areas)
    worst.push_back({{"min_xy_m", {w.min.x(), w.min.y()}},
                     {"max_xy_m", {w.max.x(), w.max.y()}},
                     {"points", w.points},
                     {"median_m", w.median},
                     {"p95_m", w.p95}});
  const MapAccuracyOptions& o = a.options;
  return {{"generator", "lidarloc map-eval"},
          {"map", {{"folder", map.folder.string()}, {"points", map.cloud.size()}, {"resolution_m", map.resolution}}},
          {"against", a.against},
          {"alignment", a.alignment
                            ? nlohmann::json{{"translation_m",
                                              {a.alignment->translation().x(), a.alignment->translation().y(),
                                               a.alignment->translation().z()}},
                                             {"rotation_deg", rotationAngle(a.alignment->linear()) / kRadiansPerDegree}}
                            : nlohmann::json(nullptr)},
          {"accuracy",
           {{"static", stats(a.static_points)},
            {"moving_objects", a.moving_known ? stats(a.moving_points) : nlohmann::json(nullptr)},
            {"beyond_max_distance", a.beyond}}},
          {"completeness",
           {{"share", a.completeness},
            {"radius_m", o.completeness_radius},
            {"samples", a.visible_samples},
            {"covered", a.covered_samples},
            {"visible_area_m2", a.visible_area},
            {"viewpoints", a.viewpoints}}},
          {"worst_areas", worst},
          {"parameters",
           {{"max_distance_m", o.max_distance},
            {"moving_margin_m", o.moving_margin},
            {"view_range_m", o.view_range},
            {"elevation_deg", {o.lower_elevation_deg, o.upper_elevation_deg}},
            {"samples_per_m2", o.samples_per_square_metre},
            {"area_cell_m", o.area_cell}}}};
}

std::string mapAccuracyMarkdown(const MapAccuracy& a, const PriorMap& map) {
  const MapAccuracyOptions& o = a.options;
  std::string md = "# Map accuracy\n\n";
  md += "Map `" + map.folder.string() + "` (" + std::to_string(map.cloud.size()) + " points at " +
        metres(map.resolution) + ") against the " + a.against + ".\n\n";
  if (a.alignment) {
    char line[200];
    std::snprintf(line, sizeof line,
                  "Aligned to the town first (the map's own frame): moved by %.3f m and turned by %.3f degrees.\n\n",
                  a.alignment->translation().norm(), rotationAngle(a.alignment->linear()) / kRadiansPerDegree);
    md += line;
  }
  md += "| points | count | mean | median | p95 | max | within " + metres(o.completeness_radius) + " |\n";
  md += "|---|---:|---:|---:|---:|---:|---:|\n";
  auto row = [&](const char* name, const DistanceStats& s) {
    char share[32];
    std::snprintf(share, sizeof share, "%.1f %%", 100 * s.within_radius);
    md += std::string("| ") + name + " | " + std::to_string(s.count) + " | " + metres(s.mean) + " | " +
          metres(s.median) + " | " + metres(s.p95) + " | " + metres(s.max) + " | " + share + " |\n";
  };
  row("static world", a.static_points);
  if (a.moving_known) row("on traffic's paths (moving objects)", a.moving_points);
  md += "\n";
  if (!a.moving_known && a.against.rfind("town", 0) == 0)
    md += "The traffic is not known (no traffic file beside the recording): moving objects are not told apart.\n\n";
  if (a.beyond)
    md += std::to_string(a.beyond) + " static points have no surface within " + metres(o.max_distance) +
          " and count as that far.\n\n";
  char completeness[256];
  if (a.visible_area > 0)
    std::snprintf(completeness, sizeof completeness,
                  "Completeness: %.1f %% of the %.0f m^2 of surface visible from %zu viewpoints has a map point "
                  "within %s (%zu of %zu samples).\n\n",
                  100 * a.completeness, a.visible_area, a.viewpoints, metres(o.completeness_radius).c_str(),
                  a.covered_samples, a.visible_samples);
  else
    std::snprintf(completeness, sizeof completeness,
                  "Completeness: %.1f %% of the reference's points have a map point within %s (%zu of %zu).\n\n",
                  100 * a.completeness, metres(o.completeness_radius).c_str(), a.covered_samples, a.visible_samples);
  md += completeness;
  if (map.resolution > o.completeness_radius)
    md +=
        "The map's resolution is coarser than the completeness radius: its points are spaced wider than the "
        "radius, so even a perfect map covers only part of its surfaces.\n\n";
  if (!a.worst_areas.empty()) {
    md +=
        "Worst areas (cells of " + metres(o.area_cell) + ", by median):\n\n| x [m] | y [m] | points | median | p95 |\n";
    md += "|---|---|---:|---:|---:|\n";
    for (const WorstArea& w : a.worst_areas) {
      char line[160];
      std::snprintf(line, sizeof line, "| %.0f..%.0f | %.0f..%.0f | %zu | %s | %s |\n", w.min.x(), w.max.x(), w.min.y(),
                    w.max.y(), w.points, metres(w.median).c_str(), metres(w.p95).c_str());
      md += line;
    }
  }
  return md;
}

}  // namespace lidarloc
