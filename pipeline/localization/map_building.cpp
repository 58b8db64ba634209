#include "pipeline/localization/map_building.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/recording/scan_read_ahead.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/registration/odometry/voxel_index.h"
#include "pipeline/simulation/raycaster.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc {
namespace {

using odometry::VoxelIndex;

// Voxel centroids (and mean intensities) of the points added; with `with_shape`, also
// the spread of each voxel's points, for its surface normal.
class VoxelAccumulator {
 public:
  VoxelAccumulator(double resolution, bool with_shape)
      : inverse_size_(static_cast<float>(1.0 / resolution)), with_shape_(with_shape) {}

  std::uint32_t add(const Eigen::Vector3f& p, float intensity) {
    const auto next = static_cast<std::uint32_t>(sums_.size());
    std::uint32_t v = index_.findOrInsert(keyOf(p, inverse_size_), next);
    if (v == VoxelIndex::kAbsent) {
      v = next;
      sums_.emplace_back(Eigen::Vector4d::Zero());
      counts_.push_back(0);
      if (with_shape_) {
        origins_.push_back(p);
        moments_.emplace_back(Eigen::Matrix3d::Zero());
      }
    }
    sums_[v] += Eigen::Vector4d(p.x(), p.y(), p.z(), intensity);
    ++counts_[v];
    if (with_shape_) {
      // About the voxel's first point, so that far-away coordinates keep their precision.
      const Eigen::Vector3d d = (p - origins_[v]).cast<double>();
      moments_[v].noalias() += d * d.transpose();
    }
    return v;
  }
  std::uint32_t find(const Eigen::Vector3f& p) const { return index_.find(keyOf(p, inverse_size_)); }
  std::size_t size() const { return sums_.size(); }

  Eigen::Vector3f centroid(std::uint32_t v) const { return (sums_[v].head<3>() / counts_[v]).cast<float>(); }
  float intensity(std::uint32_t v) const { return static_cast<float>(sums_[v].w() / counts_[v]); }
  // Unit normal of the voxel's points where they form a plane, else zero; nullopt when
  // the points are too few to tell (needs with_shape).
  std::optional<Eigen::Vector3f> normal(std::uint32_t v) const {
    constexpr std::uint32_t kMinPoints = 5;
    constexpr double kMaxPlanarityRatio = 0.1;  // smallest eigenvalue against the middle one
    if (counts_[v] < kMinPoints) return std::nullopt;
    const Eigen::Vector3d mean = sums_[v].head<3>() / counts_[v] - origins_[v].cast<double>();
    const Eigen::Matrix3d covariance = moments_[v] / counts_[v] - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
    eigen.computeDirect(covariance);
    if (!(eigen.eigenvalues()(0) <= kMaxPlanarityRatio * eigen.eigenvalues()(1))) return Eigen::Vector3f::Zero();
    return Eigen::Vector3f(eigen.eigenvectors().col(0).normalized().cast<float>());
  }

  PointCloud cloud(const std::vector<bool>& keep) const {
    PointCloud out;
    for (std::uint32_t v = 0; v < sums_.size(); ++v) {
      if (!keep.empty() && !keep[v]) continue;
      out.points.push_back(centroid(v));
      out.intensity.push_back(intensity(v));
    }
    return out;
  }

 private:
  float inverse_size_;
  bool with_shape_;
  VoxelIndex index_;
  std::vector<Eigen::Vector4d> sums_;  // x y z intensity
  std::vector<std::uint32_t> counts_;
  std::vector<Eigen::Vector3f> origins_;  // with_shape: first point
  std::vector<Eigen::Matrix3d> moments_;  // with_shape: sum of outer products about it
};

void checkResolution(double resolution) {
  if (!(resolution >= 0.02 && resolution <= 10))
    throw Error("map resolution must lie in [0.02, 10] m, got " + std::to_string(resolution));
}

// Samples a triangle on a grid of spacing `step` in its own plane: rows along its
// longest edge, so a sliver costs as many samples as its length needs.
template <typename Visit>
void sampleTriangle(const Eigen::Vector3f& a0, const Eigen::Vector3f& b0, const Eigen::Vector3f& c0, float step,
                    Visit&& visit) {
  const Eigen::Vector3f* v[3] = {&a0, &b0, &c0};
  int longest = 0;
  float longest2 = -1;
  for (int i = 0; i < 3; ++i) {
    const float l2 = (*v[(i + 1) % 3] - *v[i]).squaredNorm();
    if (l2 > longest2) longest2 = l2, longest = i;
  }
  const Eigen::Vector3f& a = *v[longest];
  const Eigen::Vector3f& b = *v[(longest + 1) % 3];
  const Eigen::Vector3f& c = *v[(longest + 2) % 3];
  const float length = std::sqrt(longest2);
  if (!(length > 0)) return visit(a);
  const Eigen::Vector3f ex = (b - a) / length;
  const float cx = (c - a).dot(ex);  // in [0, length]: ab is the longest edge
  const Eigen::Vector3f to_c = c - a - cx * ex;
  const float height = to_c.norm();
  const Eigen::Vector3f ey = height > 0 ? Eigen::Vector3f(to_c / height) : Eigen::Vector3f::Zero();
  const int columns = static_cast<int>(std::ceil(length / step));
  for (int i = 0; i <= columns; ++i) {
    const float x = length * static_cast<float>(i) / static_cast<float>(columns);
    float top = 0;
    if (x <= cx)
      top = cx > 0 ? height * x / cx : height;
    else
      top = length > cx ? height * (length - x) / (length - cx) : height;
    const int rows = static_cast<int>(std::ceil(top / step));
    for (int j = 0; j <= rows; ++j) {
      const float y = rows ? top * static_cast<float>(j) / static_cast<float>(rows) : 0.0f;
      visit(Eigen::Vector3f(a + x * ex + y * ey));
    }
  }
}

// The survey scanner: a 360-degree scanner driven along the outer lane of both
// directions of every road, scanning every few metres. Its elevation range covers
// what the vehicles' LIDARs see (the widest preset reaches +-22.5 degrees).
constexpr double kSurveySpacing = 8.0;  // [m] between scan positions along a road
constexpr double kSurveyHeight = 2.0;   // [m] above the road
constexpr double kSurveyStepDeg = 0.5;  // [deg] between rays, in azimuth and elevation

}  // namespace

std::vector<Eigen::Vector3f> surveyPositions(const sim::Town& town) {
  std::vector<Eigen::Vector3f> positions;
  const Eigen::AlignedBox2d bounds = town.bounds();
  auto along = [&](const sim::RoadLine& road, bool north_south) {
    const double offset = road.laneOffset(road.lanes_per_direction - 1);
    const double lo = north_south ? bounds.min().y() : bounds.min().x();
    const double hi = north_south ? bounds.max().y() : bounds.max().x();
    for (double side : {-offset, offset})
      for (double t = lo + kSurveySpacing / 2; t < hi; t += kSurveySpacing) {
        const double x = north_south ? road.coordinate + side : t;
        const double y = north_south ? t : road.coordinate + side;
        positions.emplace_back(x, y, town.groundHeight(x, y) + kSurveyHeight);
      }
  };
  for (const sim::RoadLine& road : town.roads().columns) along(road, true);
  for (const sim::RoadLine& road : town.roads().rows) along(road, false);
  return positions;
}

namespace {

// Which triangles of the town the survey scanner sees (1) from some position.
std::vector<std::uint8_t> surveyVisibleTriangles(const sim::Town& town) {
  const sim::RayCaster caster(town.mesh());
  std::vector<Eigen::Vector3f> directions;
  for (double e = -kSurveyElevationDeg; e <= kSurveyElevationDeg + 1e-9; e += kSurveyStepDeg)
    for (double a = 0; a < 360.0 - 1e-9; a += kSurveyStepDeg)
      directions.emplace_back(std::cos(e * kRadiansPerDegree) * std::cos(a * kRadiansPerDegree),
                              std::cos(e * kRadiansPerDegree) * std::sin(a * kRadiansPerDegree),
                              std::sin(e * kRadiansPerDegree));
  const std::vector<Eigen::Vector3f> positions = surveyPositions(town);
  tbb::enumerable_thread_specific<std::vector<std::uint8_t>> seen(
      [&] { return std::vector<std::uint8_t>(town.mesh().triangleCount(), 0); });
  Progress progress("surveying " + town.name(), positions.size(), "positions");
  constexpr std::size_t kChunk = 64;  // positions between progress updates
  for (std::size_t chunk = 0; chunk < positions.size(); chunk += kChunk) {
    throwIfInterrupted();
    const std::size_t end = std::min(positions.size(), chunk + kChunk);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(chunk, end, 1), [&](const auto& range) {
      std::vector<sim::Ray> rays(directions.size());
      std::vector<sim::Hit> hits(directions.size());
      std::vector<std::uint8_t>& visible = seen.local();
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        for (std::size_t r = 0; r < directions.size(); ++r)
          rays[r] = {positions[i], directions[r], static_cast<float>(kSurveyRange), 0.0f, true};
        caster.intersect(rays.data(), hits.data(), rays.size());
        for (const sim::Hit& hit : hits)
          if (hit.valid()) visible[hit.triangle] = 1;
      }
    });
    progress.advance(end - chunk);
  }
  progress.finish();
  std::vector<std::uint8_t> visible(town.mesh().triangleCount(), 0);
  for (const auto& part : seen)
    for (std::size_t t = 0; t < part.size(); ++t) visible[t] |= part[t];
  return visible;
}

// A ray shows a planar voxel empty only when it crosses the plane at least this steeply.
constexpr double kMinCrossingAngleDeg = 10.0;

// Frame i's points in range, deskewed, in the sensor frame at the frame's timestamp.
std::vector<Eigen::Vector3f> framePoints(const Frame& frame, const Recording& recording,
                                         const std::vector<std::optional<Pose>>& poses, std::size_t i,
                                         const RecordingMapOptions& options, odometry::SweepDeskewer& deskewer,
                                         std::vector<float>* intensity) {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> times;
  const auto min2 = static_cast<float>(options.min_range * options.min_range);
  const auto max2 = static_cast<float>(options.max_range * options.max_range);
  if (intensity) intensity->clear();
  for (std::size_t k = 0; k < frame.cloud.size(); ++k) {
    const float r2 = frame.cloud.points[k].squaredNorm();
    if (r2 < min2 || r2 > max2) continue;
    points.push_back(frame.cloud.points[k]);
    if (frame.cloud.hasTime()) times.push_back(frame.cloud.time[k]);
    if (intensity) intensity->push_back(frame.cloud.intensity[k]);
  }
  if (frame.cloud.hasTime())
    if (const auto velocity = velocityAt(recording, poses, i)) {
      std::vector<Eigen::Vector3f> deskewed;
      deskewer.deskew(points, times, *velocity, deskewed);
      return deskewed;
    }
  return points;
}

}  // namespace

std::optional<odometry::Vector6d> velocityAt(const Recording& recording, const std::vector<std::optional<Pose>>& poses,
                                             std::size_t i) {
  auto between = [&](std::size_t a, std::size_t b) -> std::optional<odometry::Vector6d> {
    if (b >= poses.size() || !poses[a] || !poses[b]) return std::nullopt;
    const double dt = recording.info(b).timestamp - recording.info(a).timestamp;
    if (!(dt > 0)) return std::nullopt;
    return odometry::se3Log(poses[a]->inverse() * *poses[b]) / dt;
  };
  if (i > 0)
    if (auto v = between(i - 1, i)) return v;
  return between(i, i + 1);
}

PriorMap surveyMap(const sim::Town& town, const SurveyMapOptions& options) {
  checkResolution(options.resolution);
  if (!(options.max_height > 0)) throw Error("survey map max height must be positive");
  const sim::TriangleMesh& mesh = town.mesh();
  const std::vector<std::uint8_t> visible = surveyVisibleTriangles(town);
  VoxelAccumulator voxels(options.resolution, false);
  const auto step = static_cast<float>(options.resolution / 2);
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    if (!visible[t] || mesh.surface[t] == sim::Surface::TrafficCar) continue;
    const auto& tri = mesh.triangles[t];
    const float reflectivity = mesh.reflectivity[t];
    sampleTriangle(mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]], step,
                   [&](const Eigen::Vector3f& p) {
                     if (p.z() - town.groundHeight(p.x(), p.y()) <= options.max_height) voxels.add(p, reflectivity);
                   });
  }
  PriorMap map;
  map.cloud = voxels.cloud({});
  map.resolution = options.resolution;
  map.frame = "world frame of the simulated town " + town.name() +
              " (x east, y north, z up, metres): the frame of its recordings' ground truth";
  map.source = {{"kind", "survey"},
                {"town", town.name()},
                {"layout_seed", town.layoutSeed()},
                {"max_height_m", options.max_height},
                {"survey",
                 {{"spacing_m", kSurveySpacing},
                  {"scanner_height_m", kSurveyHeight},
                  {"range_m", kSurveyRange},
                  {"elevation_deg", kSurveyElevationDeg},
                  {"ray_step_deg", kSurveyStepDeg}}}};
  return map;
}

PriorMap mapFromRecording(const Recording& recording, const std::vector<std::optional<Pose>>& poses,
                          const RecordingMapOptions& options, RecordingMapStats* stats) {
  checkResolution(options.resolution);
  if (!(options.min_range >= 0 && options.min_range < options.max_range))
    throw Error("map range limits must satisfy 0 <= min_range < max_range");
  if (poses.size() != recording.size())
    throw Error("expected a pose per frame of " + recording.root().string() + " (" + std::to_string(recording.size()) +
                "), got " + std::to_string(poses.size()));
  std::vector<std::size_t> frames;
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (poses[i]) frames.push_back(i);
  if (frames.empty()) throw InputError(recording.root(), "no frame has a pose to place its scan in the map");
  if (recording.info(0).scan_path.empty()) throw InputError(recording.root(), "has no scans (poses only)");

  RecordingMapStats s;
  VoxelAccumulator voxels(options.resolution, options.remove_moving);
  std::vector<std::uint32_t> hit_scans;
  std::vector<std::size_t> last_hit;  // per voxel: 1 + the last frame that hit it
  odometry::SweepDeskewer deskewer;
  std::vector<float> intensity;
  {
    Progress progress("accumulating", frames.size());
    ScanReadAhead scans(recording, frames);
    for (std::size_t i : frames) {
      throwIfInterrupted();
      const std::vector<Eigen::Vector3f> points =
          framePoints(scans.next(), recording, poses, i, options, deskewer, &intensity);
      const Eigen::Isometry3f pose = poses[i]->cast<float>();
      for (std::size_t k = 0; k < points.size(); ++k) {
        const std::uint32_t v = voxels.add(pose * points[k], intensity[k]);
        if (v >= hit_scans.size()) hit_scans.resize(v + 1, 0), last_hit.resize(v + 1, 0);
        if (last_hit[v] != i + 1) last_hit[v] = i + 1, ++hit_scans[v];
      }
      s.points += points.size();
      progress.advance();
    }
  }
  s.frames = frames.size();
  s.voxels = voxels.size();

  std::vector<bool> keep;
  if (options.remove_moving) {
    std::vector<Eigen::Vector3f> centroids(voxels.size());
    std::vector<std::optional<Eigen::Vector3f>> normals(voxels.size());
    for (std::uint32_t v = 0; v < voxels.size(); ++v) centroids[v] = voxels.centroid(v), normals[v] = voxels.normal(v);
    const float min_crossing = static_cast<float>(std::sin(kMinCrossingAngleDeg * kRadiansPerDegree));
    std::vector<std::uint32_t> through_scans(voxels.size(), 0);
    const auto half = static_cast<float>(options.resolution / 2);
    const float ray_voxel_inverse = 1.0f / static_cast<float>(2 * options.resolution);
    tbb::enumerable_thread_specific<std::vector<std::uint32_t>> seen_through;
    Progress progress("removing moving objects", frames.size());
    ScanReadAhead scans(recording, frames);
    for (std::size_t i : frames) {
      throwIfInterrupted();
      const std::vector<Eigen::Vector3f> points =
          framePoints(scans.next(), recording, poses, i, options, deskewer, nullptr);
      const Eigen::Isometry3f pose = poses[i]->cast<float>();
      // One ray per voxel of twice the map resolution.
      VoxelIndex ray_cells;
      std::vector<Eigen::Vector3f> ends;
      for (const Eigen::Vector3f& p : points) {
        const Eigen::Vector3f w = pose * p;
        const std::uint32_t v = voxels.find(w);
        if (v != VoxelIndex::kAbsent) last_hit[v] = i + 1;
        if (ray_cells.findOrInsert(keyOf(p, ray_voxel_inverse), 0) == VoxelIndex::kAbsent) ends.push_back(w);
      }
      const Eigen::Vector3f origin = pose.translation();
      for (auto& list : seen_through) list.clear();
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ends.size(), 512), [&](const auto& range) {
        std::vector<std::uint32_t>& out = seen_through.local();
        for (std::size_t r = range.begin(); r != range.end(); ++r) {
          const Eigen::Vector3f ray = ends[r] - origin;
          const float length = ray.norm();
          const Eigen::Vector3f dir = ray / length;
          const float stop = 0.9f * length - 2 * half;
          std::uint32_t previous = VoxelIndex::kAbsent;
          for (float t = static_cast<float>(options.min_range); t < stop; t += half) {
            const std::uint32_t v = voxels.find(origin + t * dir);
            if (v == VoxelIndex::kAbsent || v == previous) continue;
            previous = v;
            const Eigen::Vector3f offset = centroids[v] - origin;
            if ((offset - offset.dot(dir) * dir).squaredNorm() >= half * half) continue;
            // A ray that grazes a surface (far ground) passes near its points without
            // showing that they are gone; a voxel of a few points may be such a surface.
            const std::optional<Eigen::Vector3f>& n = normals[v];
            if (n && (n->isZero() || std::abs(n->dot(dir)) >= min_crossing)) out.push_back(v);
          }
        }
      });
      std::vector<std::uint32_t> through;
      for (const auto& list : seen_through) through.insert(through.end(), list.begin(), list.end());
      std::sort(through.begin(), through.end());
      through.erase(std::unique(through.begin(), through.end()), through.end());
      for (std::uint32_t v : through)
        if (last_hit[v] != i + 1) ++through_scans[v];
      progress.advance();
    }
    keep.resize(voxels.size());
    for (std::uint32_t v = 0; v < voxels.size(); ++v) {
      keep[v] = !(through_scans[v] >= 2 && through_scans[v] > hit_scans[v]);
      s.removed_voxels += keep[v] ? 0 : 1;
    }
  }

  PriorMap map;
  map.cloud = voxels.cloud(keep);
  map.resolution = options.resolution;
  map.frame = "world frame of the recording's poses";
  map.source = {{"kind", "recording"},
                {"recording", std::filesystem::absolute(recording.root()).lexically_normal().string()},
                {"layout", layoutName(recording.layout())},
                {"frames", s.frames},
                {"min_range_m", options.min_range},
                {"max_range_m", options.max_range},
                {"moving_objects_removed", options.remove_moving},
                {"removed_voxels", s.removed_voxels}};
  if (stats) *stats = s;
  return map;
}

}  // namespace lidarloc
