#include "pipeline/localization/localizer.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <numeric>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/localization/global_search.h"
#include "pipeline/recording/scan_read_ahead.h"
#include "pipeline/registration/odometry/downsampling.h"
#include "pipeline/registration/odometry/lidarloc_odometry.h"
#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/registration/odometry/scan_to_map.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc {
using nlohmann::json;
namespace {

// Heading hypotheses of the start search are this far apart [deg].
constexpr double kAcquireYawStepDeg = 5.0;
// Kernel scale per metre of correspondence distance: wide stages pull the scan in,
// the fine stage weighs down what is not on the map's surfaces.
constexpr double kKernelPerDistance = 1.0 / 3.0;
constexpr double kFineKernelPerDistance = 0.2;
// Where the map is not planar its points are up to a resolution apart: a scan point
// on it may lie this many inlier distances from the nearest one.
constexpr float kOffPlaneInlierFactor = 2.5f;
// A start is taken only when its inlier ratio beats that of any other place by this
// much (right global starts win by 0.3 or more; wrong ones by a few hundredths).
constexpr double kMinStartMargin = 0.15;
// A lost track searches the map around its prediction every this many frames (the
// search costs several times a tracked frame).
constexpr int kLostSearchEvery = 5;
// [m] start hypotheses that end farther apart than this are different places.
constexpr double kDistinctPlaces = 2.0;
// A start from many hypotheses aligns the scan's points within this radius [m] of the
// sensor coarsely for each, and verifies the best this many distinct places in full.
constexpr double kCoarseStartRadius = 50.0;
constexpr std::size_t kVerifiedStarts = 3;
// [m] points this far above the scan's ground score the coarse pass.
constexpr float kStructureAboveGround = 1.0f;
// [m] edge of the square tiles in which the map is loaded around the vehicle.
constexpr double kTileSize = 25.0;

Pose yawedAboutOrigin(const Pose& pose, double yaw) {
  Pose out = pose;
  out.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
  return out;
}

double parseNumber(const std::string& text, const std::string& whole) {
  double value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value))
    throw Error("--init " + whole + ": '" + text + "' is not a number (expected gt, global or X,Y,Z,YAW_DEG)");
  return value;
}

}  // namespace

// ---------------------------------------------------------------- parameters
LocalizationParams LocalizationParams::fromParameters(const json& params) {
  const ParameterReader p("localize", params);
  LocalizationParams l;
  l.min_range = p.positive("min_range", true);
  l.max_range = p.positive("max_range");
  if (l.min_range >= l.max_range) throw Error("localize parameter 'min_range' must be below max_range");
  l.map_voxel = p.positive("map_voxel");
  l.map_points_per_voxel = p.integer("map_points_per_voxel", 1);
  if (l.map_points_per_voxel > 255) throw Error("localize parameter 'map_points_per_voxel' must be at most 255");
  l.source_voxel = p.positive("source_voxel");
  l.tracking_distance = p.positive("tracking_distance");
  l.fine_distance = p.positive("fine_distance");
  l.max_iterations = p.integer("max_iterations", 1);
  l.convergence = p.positive("convergence");
  l.inlier_distance = p.positive("inlier_distance");
  l.min_inlier_ratio = p.ratio("min_inlier_ratio");
  l.min_constraint = p.positive("min_constraint", true);
  l.max_correction_m = p.positive("max_correction_m");
  l.max_correction_deg = p.positive("max_correction_deg");
  l.lost_after = p.integer("lost_after", 1);
  l.acquire_voxel = p.positive("acquire_voxel");
  l.acquire_distance = p.positive("acquire_distance");
  l.acquire_yaw_deg = p.positive("acquire_yaw_deg", true);
  if (l.acquire_yaw_deg > 180) throw Error("localize parameter 'acquire_yaw_deg' must be at most 180");
  return l;
}

json LocalizationParams::toJson() const {
  return {{"min_range", min_range},
          {"max_range", max_range},
          {"map_voxel", map_voxel},
          {"map_points_per_voxel", map_points_per_voxel},
          {"source_voxel", source_voxel},
          {"tracking_distance", tracking_distance},
          {"fine_distance", fine_distance},
          {"max_iterations", max_iterations},
          {"convergence", convergence},
          {"inlier_distance", inlier_distance},
          {"min_inlier_ratio", min_inlier_ratio},
          {"min_constraint", min_constraint},
          {"max_correction_m", max_correction_m},
          {"max_correction_deg", max_correction_deg},
          {"lost_after", lost_after},
          {"acquire_voxel", acquire_voxel},
          {"acquire_distance", acquire_distance},
          {"acquire_yaw_deg", acquire_yaw_deg}};
}

const char* startKindName(LocalizationStart::Kind kind) {
  switch (kind) {
    case LocalizationStart::Kind::GroundTruth:
      return "gt";
    case LocalizationStart::Kind::Guess:
      return "guess";
    case LocalizationStart::Kind::Global:
      return "global";
  }
  return "";
}

LocalizationStart parseLocalizationStart(const std::string& text) {
  LocalizationStart start;
  if (text == "gt") return start;
  if (text == "global") {
    start.kind = LocalizationStart::Kind::Global;
    return start;
  }
  std::vector<double> values;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    values.push_back(parseNumber(text.substr(begin, comma - begin), text));
    begin = comma + 1;
  }
  if (values.size() != 4)
    throw Error("--init " + text + ": expected gt, global or four numbers X,Y,Z,YAW_DEG, got " +
                std::to_string(values.size()));
  for (int i = 0; i < 3; ++i)
    if (std::abs(values[i]) > 1e9) throw Error("--init " + text + ": a position beyond 1e9 m");
  start.kind = LocalizationStart::Kind::Guess;
  start.guess = makePose({values[0], values[1], values[2]}, RollPitchYaw{0, 0, values[3] * kRadiansPerDegree});
  return start;
}

// ---------------------------------------------------------------- localizer
// The prior map in square tiles, so that only the part around the vehicle is loaded
// into a search structure: memory and start-up stay independent of the map's size.
class MapTiles {
 public:
  using Loaded = std::unordered_set<std::uint64_t>;  // tiles in a search structure

  MapTiles(const PointCloud& cloud, double tile_size) : cloud_(cloud), size_(tile_size) {
    for (std::uint32_t i = 0; i < cloud.points.size(); ++i)
      tiles_[pack(cell(cloud.points[i].x()), cell(cloud.points[i].y()))].push_back(i);
  }

  // Loads the tiles whose centre lies within `radius` of `position` (in x and y) into
  // `map`, and forgets those beyond radius + one tile (dropping the map's voxels beyond
  // radius + two tiles). Points already in the map are not added twice (the map keeps
  // its points apart), so a tile loaded again is harmless.
  void update(const Eigen::Vector3f& position, float radius, odometry::LocalMap& map, Loaded& loaded) const {
    const float keep = radius + static_cast<float>(size_);
    for (auto it = loaded.begin(); it != loaded.end();)
      it = centreDistance(*it, position) > keep ? loaded.erase(it) : std::next(it);
    map.removeFarFrom(position, keep + static_cast<float>(size_));
    const auto reach = static_cast<std::int32_t>(std::ceil(radius / size_)) + 1;
    const std::int32_t cx = cell(position.x()), cy = cell(position.y());
    std::vector<Eigen::Vector3f> points;
    for (std::int32_t x = cx - reach; x <= cx + reach; ++x)
      for (std::int32_t y = cy - reach; y <= cy + reach; ++y) {
        const std::uint64_t key = pack(x, y);
        const auto tile = tiles_.find(key);
        if (tile == tiles_.end() || loaded.count(key) || centreDistance(key, position) > radius) continue;
        for (std::uint32_t i : tile->second) points.push_back(cloud_.points[i]);
        loaded.insert(key);
      }
    if (!points.empty()) map.add(points);
  }

  std::size_t memoryBytes() const {
    std::size_t bytes = tiles_.size() * 64;
    for (const auto& [key, indices] : tiles_) bytes += indices.capacity() * sizeof(std::uint32_t);
    return bytes;
  }

 private:
  std::int32_t cell(float v) const { return static_cast<std::int32_t>(std::floor(v / size_)); }
  static std::uint64_t pack(std::int32_t x, std::int32_t y) {
    return static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) << 32 | static_cast<std::uint32_t>(y);
  }
  float centreDistance(std::uint64_t key, const Eigen::Vector3f& position) const {
    const auto x = static_cast<std::int32_t>(static_cast<std::uint32_t>(key >> 32));
    const auto y = static_cast<std::int32_t>(static_cast<std::uint32_t>(key));
    const Eigen::Vector2d centre((x + 0.5) * size_, (y + 0.5) * size_);
    return static_cast<float>((centre - position.head<2>().cast<double>()).norm());
  }

  const PointCloud& cloud_;
  double size_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> tiles_;
};

struct MapLocalizer::Impl {
  LocalizationParams params;
  PlausibilityLimits limits;
  std::unique_ptr<Registration> odometry;
  MapTiles tiles;
  odometry::LocalMap track_map;
  MapTiles::Loaded track_tiles;
  std::optional<Eigen::Vector3f> window_centre;  // where the loaded part of the map was last moved
  odometry::ScanDownsampler downsampler;
  odometry::ScanDownsampler::Settings downsampling;
  odometry::DownsampledScan scan;
  odometry::SweepDeskewer deskewer;
  std::vector<Eigen::Vector3f> deskewed;

  StartReport start_report;
  bool has_pose = false;
  Pose pose = Pose::Identity();
  double last_timestamp = 0;
  Pose last_motion = Pose::Identity();
  int bridged_in_a_row = 0;

  Impl(const PriorMap& prior, const LocalizationParams& p, const json& odometry_params,
       const PlausibilityLimits& odometry_limits)
      : params(p),
        limits(odometry_limits),
        odometry(createLidarlocOdometry(odometry_params)),
        tiles(prior.cloud, kTileSize),
        track_map(static_cast<float>(p.map_voxel), p.map_points_per_voxel) {
    const auto source = static_cast<float>(p.source_voxel);
    downsampling = {static_cast<float>(p.min_range), static_cast<float>(p.max_range), source / 3, source};
  }

  // The loaded part of the map covers the sensor's range around the vehicle; it moves
  // when the vehicle has moved half a tile.
  float windowRadius() const { return static_cast<float>(params.max_range + kTileSize); }
  void moveWindow(const Eigen::Vector3f& position) {
    if (window_centre && (position - *window_centre).head<2>().norm() < kTileSize / 2) return;
    tiles.update(position, windowRadius(), track_map, track_tiles);
    window_centre = position;
  }

  struct Match {
    odometry::AlignmentResult aligned;  // motion: the pose in the map frame
    double inlier_ratio = 0;
    double constraint = 0;  // see assess()
  };

  // Coarse-to-fine alignment of the source from a start pose, through stages of
  // decreasing correspondence distance.
  Match align(const std::vector<Eigen::Vector3f>& source, const Pose& start,
              const std::vector<std::pair<const odometry::LocalMap*, double>>& stages, double fine_kernel) const {
    Match m;
    m.aligned.motion = start;
    int iterations = 0;
    for (std::size_t s = 0; s < stages.size(); ++s) {
      odometry::AlignmentSettings settings;
      settings.max_correspondence_distance = static_cast<float>(stages[s].second);
      const bool last = s + 1 == stages.size();
      settings.kernel_scale = last ? fine_kernel : kKernelPerDistance * stages[s].second;
      settings.max_iterations = params.max_iterations;
      settings.convergence_step = params.convergence;
      m.aligned = odometry::alignToMap(source, *stages[s].first, Pose::Identity(), m.aligned.motion, settings);
      iterations += m.aligned.iterations;
      if (!m.aligned.converged) break;
    }
    m.aligned.iterations = iterations;
    return m;
  }

  // How well the scan sits on the map at a pose. inlier_ratio: the share of its
  // points on the map's surfaces (within inlier_distance of the plane where the map is
  // planar, within kOffPlaneInlierFactor times that of the nearest map point
  // elsewhere: poles, corners, vegetation). constraint: how well those points pin the
  // position down in its weakest horizontal direction, from 0 (ground alone, or walls
  // of one direction only) to 1/2 (surfaces facing every way), so that a scan of the
  // road alone is not mistaken for a match.
  // The fine assessment, against the tracking map; the start search's first pass
  // assesses against its coarse map with limits scaled to its voxel.
  void assess(const std::vector<Eigen::Vector3f>& source, Match& m) const {
    assess(source, m, track_map, params.inlier_distance, params.fine_distance);
  }
  void assess(const std::vector<Eigen::Vector3f>& source, Match& m, const odometry::LocalMap& map,
              double inlier_distance, double search_distance) const {
    if (source.empty()) return;
    const Eigen::Matrix3f rotation = m.aligned.motion.linear().cast<float>();
    const Eigen::Vector3f translation = m.aligned.motion.translation().cast<float>();
    const auto plane_limit = static_cast<float>(inlier_distance);
    const float point_limit = kOffPlaneInlierFactor * plane_limit;
    std::size_t on_map = 0;
    Eigen::Matrix2d directions = Eigen::Matrix2d::Zero();
    odometry::LocalMap::Neighbor neighbor;
    for (const Eigen::Vector3f& p : source) {
      const Eigen::Vector3f q = rotation * p + translation;
      if (!map.nearest(q, static_cast<float>(search_distance), neighbor)) continue;
      const Eigen::Vector4f plane = map.plane(neighbor.voxel);
      if (plane.head<3>().squaredNorm() > 0) {
        if (!(std::abs(plane.head<3>().dot(q) + plane.w()) < plane_limit)) continue;
        const Eigen::Vector2d n = plane.head<2>().cast<double>();
        directions.noalias() += n * n.transpose();
      } else {
        if (!(neighbor.distance2 < point_limit * point_limit)) continue;
        directions += 0.5 * Eigen::Matrix2d::Identity();
      }
      ++on_map;
    }
    m.inlier_ratio = static_cast<double>(on_map) / static_cast<double>(source.size());
    if (on_map == 0) return;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(directions / static_cast<double>(on_map));
    m.constraint = eigen.eigenvalues()(0);
  }

  Match track(const std::vector<Eigen::Vector3f>& source, const Pose& predicted) const {
    Match m = align(source, predicted, {{&track_map, params.tracking_distance}, {&track_map, params.fine_distance}},
                    kFineKernelPerDistance * params.fine_distance);
    assess(source, m);
    return m;
  }

  static std::vector<double> headingOffsets(double yaw_range_deg) {
    std::vector<double> yaws = {0};
    for (double y = kAcquireYawStepDeg; y <= yaw_range_deg + 1e-9; y += kAcquireYawStepDeg) {
      yaws.push_back(y);
      yaws.push_back(-y);
    }
    return yaws;
  }

  // The first pass of a start from many hypotheses: the scan's near part aligned in the
  // coarse stages only, against a coarse map of the hypothesis' surroundings, and
  // assessed there. Cheap enough for every hypothesis; the best few are verified in full.
  // near_source: the scan's points within kCoarseStartRadius; structure: those of them
  // above the ground, which score the match (the ground matches anywhere).
  // The hypothesis' heading is taken as it is: the place search's is good to a sector.
  Match coarseAcquire(const std::vector<Eigen::Vector3f>& near_source, const std::vector<Eigen::Vector3f>& structure,
                      const Pose& guess) const {
    throwIfInterrupted();
    odometry::LocalMap coarse_map(static_cast<float>(params.acquire_voxel), params.map_points_per_voxel);
    MapTiles::Loaded coarse_tiles;
    tiles.update(guess.translation().cast<float>(), static_cast<float>(kCoarseStartRadius + kTileSize), coarse_map,
                 coarse_tiles);
    Match m =
        align(near_source, guess, {{&coarse_map, params.acquire_distance}, {&coarse_map, params.acquire_distance / 2}},
              kKernelPerDistance * params.acquire_distance / 2);
    if (m.aligned.converged) assess(structure, m, coarse_map, params.inlier_distance, params.acquire_distance / 2);
    return m;
  }

  // The start search: heading hypotheses around the guess, each aligned from far to
  // near; the one with the most of the scan on the map wins.
  Match acquire(const std::vector<Eigen::Vector3f>& source, const Pose& guess, double yaw_range_deg) {
    moveWindow(guess.translation().cast<float>());
    return acquireIn(source, source, guess, yaw_range_deg, track_map, windowRadius());
  }

  // A start hypothesis verified in full on the scan's near part and scored on its
  // structure, in a map of its own surroundings (the tracking window stays put).
  Match verifyStart(const std::vector<Eigen::Vector3f>& near_source, const std::vector<Eigen::Vector3f>& structure,
                    const Pose& guess) const {
    const auto radius = static_cast<float>(kCoarseStartRadius + kTileSize);
    odometry::LocalMap fine_map(static_cast<float>(params.map_voxel), params.map_points_per_voxel);
    MapTiles::Loaded fine_tiles;
    tiles.update(guess.translation().cast<float>(), radius, fine_map, fine_tiles);
    return acquireIn(near_source, structure, guess, 0, fine_map, radius);
  }

  // The start search around a guess: source aligned, scored assessed, against
  // fine_map, which holds the map within radius of the guess.
  Match acquireIn(const std::vector<Eigen::Vector3f>& source, const std::vector<Eigen::Vector3f>& scored,
                  const Pose& guess, double yaw_range_deg, const odometry::LocalMap& fine_map, float radius) const {
    odometry::LocalMap acquire_map(static_cast<float>(params.acquire_voxel), params.map_points_per_voxel);
    MapTiles::Loaded acquire_tiles;
    tiles.update(guess.translation().cast<float>(), radius, acquire_map, acquire_tiles);
    // The best converged heading; where none converged, the best of the others, so that
    // a place that does not settle still counts against a start elsewhere.
    Match best;
    bool found = false;
    for (double yaw : headingOffsets(yaw_range_deg)) {
      throwIfInterrupted();
      Match m = align(source, yawedAboutOrigin(guess, yaw * kRadiansPerDegree),
                      {{&acquire_map, params.acquire_distance},
                       {&acquire_map, params.acquire_distance / 2},
                       {&fine_map, params.tracking_distance},
                       {&fine_map, params.fine_distance}},
                      kFineKernelPerDistance * params.fine_distance);
      assess(scored, m, fine_map, params.inlier_distance, params.fine_distance);
      const bool better = m.aligned.converged
                              ? !best.aligned.converged || m.inlier_ratio > best.inlier_ratio
                              : !best.aligned.converged && (!found || m.inlier_ratio > best.inlier_ratio);
      if (better) best = m;
      found = true;
    }
    return best;
  }

  // The start from one hypothesis: searched within yaw_range_deg of it. From several:
  // all of them in a coarse first pass, then the best kVerifiedStarts distinct places
  // in full from where the first pass left them.
  std::vector<Match> acquireAmong(const std::vector<Eigen::Vector3f>& source, const std::vector<Pose>& starts,
                                  double yaw_range_deg) {
    if (starts.size() == 1) return {acquire(source, starts.front(), yaw_range_deg)};
    std::vector<Eigen::Vector3f> near_source, structure;
    std::vector<float> heights;
    for (const Eigen::Vector3f& p : source)
      if (p.head<2>().norm() <= kCoarseStartRadius) near_source.push_back(p), heights.push_back(p.z());
    if (near_source.empty()) return {Match{}};
    // The ground: the lowest tenth of the points, give or take a metre.
    std::nth_element(heights.begin(), heights.begin() + heights.size() / 10, heights.end());
    const float ground = heights[heights.size() / 10];
    for (const Eigen::Vector3f& p : near_source)
      if (p.z() > ground + kStructureAboveGround) structure.push_back(p);
    std::vector<Match> coarse;
    for (const Pose& start : starts) coarse.push_back(coarseAcquire(near_source, structure, start));
    std::vector<std::size_t> order(coarse.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return coarse[a].inlier_ratio > coarse[b].inlier_ratio; });
    std::vector<Match> verified;
    std::vector<Eigen::Vector3d> places;
    for (std::size_t i : order) {
      if (verified.size() == kVerifiedStarts || !coarse[i].aligned.converged) break;
      const Eigen::Vector3d place = coarse[i].aligned.motion.translation();
      if (std::any_of(places.begin(), places.end(),
                      [&](const Eigen::Vector3d& q) { return (q - place).norm() <= kDistinctPlaces; }))
        continue;
      places.push_back(place);
      verified.push_back(verifyStart(near_source, structure, coarse[i].aligned.motion));
    }
    // A start is only as certain as it is unlike the other places: when every
    // hypothesis was pulled into one place, hypotheses that began elsewhere are
    // verified from where they began until one ends at another place.
    std::size_t tried = 0;
    for (std::size_t i = 0; i < starts.size() && places.size() == 1 && tried < kVerifiedStarts; ++i) {
      if ((starts[i].translation() - places.front()).norm() <= kDistinctPlaces) continue;
      ++tried;
      Match m = verifyStart(near_source, structure, starts[i]);
      if ((m.aligned.motion.translation() - places.front()).norm() > kDistinctPlaces) {
        places.push_back(m.aligned.motion.translation());
        verified.push_back(m);
      }
    }
    return verified.empty() ? std::vector<Match>{Match{}} : verified;
  }

  bool acceptable(const Match& m, const Pose& predicted, bool check_correction) const {
    if (!m.aligned.converged || !m.aligned.motion.matrix().allFinite() || m.inlier_ratio < params.min_inlier_ratio ||
        m.constraint < params.min_constraint)
      return false;
    if (!check_correction) return true;
    // The prediction of a bridged frame carries the odometry's drift since the last
    // match: the correction allowed grows with the frames bridged.
    const double frames = 1.0 + bridged_in_a_row;
    const Pose correction = predicted.inverse() * m.aligned.motion;
    return correction.translation().norm() <= frames * params.max_correction_m &&
           rotationAngle(correction.linear()) <= frames * params.max_correction_deg * kRadiansPerDegree;
  }

  // The odometry's motion since the last scan: its estimate, or the last motion
  // where the estimate is implausible.
  Pose odometryMotion(const PointCloud& cloud, double timestamp) {
    const FrameRegistration estimate = odometry->estimate(cloud, timestamp);
    Pose motion = Pose::Identity();
    if (has_pose) {
      const bool plausible = implausibility(estimate, timestamp - last_timestamp, limits).empty();
      motion = plausible ? estimate.motion : last_motion;
    }
    odometry->commit(motion);
    return motion;
  }

  const std::vector<Eigen::Vector3f>& sourcePoints(const PointCloud& cloud, const Pose& motion, double dt) {
    downsampler.downsample(cloud, downsampling, scan);
    if (scan.coarse.empty())
      throw Error("localize: none of the scan's " + std::to_string(cloud.size()) + " points lies within [" +
                  std::to_string(params.min_range) + ", " + std::to_string(params.max_range) + "] m");
    if (scan.coarse_time.empty() || !(dt > 0)) return scan.coarse;
    deskewer.deskew(scan.coarse, scan.coarse_time, odometry::se3Log(motion) / dt, deskewed);
    return deskewed;
  }

  // starts: the first scan's hypotheses (see acquireAmong; the best match wins); empty
  // for every later scan.
  LocalizedFrame localize(const PointCloud& cloud, double timestamp, const std::vector<Pose>& starts,
                          double yaw_range_deg) {
    const auto begin = std::chrono::steady_clock::now();
    if (!has_pose && starts.empty()) throw Error("localize: the first scan needs a start pose");
    const double dt = has_pose ? timestamp - last_timestamp : 0.0;
    const Pose motion = odometryMotion(cloud, timestamp);
    const std::vector<Eigen::Vector3f>& source = sourcePoints(cloud, motion, dt);
    Pose predicted = has_pose ? Pose(pose * motion) : starts.front();

    LocalizedFrame out;
    Match match;
    bool accepted = false;
    if (!has_pose) {
      start_report = StartReport{};
      start_report.hypotheses = starts.size();
      const std::vector<Match> matches = acquireAmong(source, starts, yaw_range_deg);
      std::size_t best = 0;
      for (std::size_t i = 1; i < matches.size(); ++i)
        if (matches[i].aligned.converged && matches[i].inlier_ratio > matches[best].inlier_ratio) best = i;
      match = matches[best];
      // Many hypotheses: the first frame's motion is measured from the place found.
      if (starts.size() > 1 && match.aligned.converged) predicted = match.aligned.motion;
      accepted = acceptable(match, predicted, false);
      start_report.inlier_ratio = match.inlier_ratio;
      // The runner-up elsewhere: a start is only as certain as it is unlike the others.
      for (const Match& m : matches)
        if ((m.aligned.motion.translation() - match.aligned.motion.translation()).norm() > kDistinctPlaces)
          start_report.runner_up_inlier_ratio = std::max(start_report.runner_up_inlier_ratio, m.inlier_ratio);
      if (!accepted && match.aligned.converged && match.inlier_ratio >= params.min_inlier_ratio) {
        char message[256];
        std::snprintf(message, sizeof message,
                      "localize: the first scan lies on the map, but what it sees pins its position down too "
                      "weakly (constraint %.2f, %.2f needed: walls of one direction only, or the road alone)",
                      match.constraint, params.min_constraint);
        throw Error(message);
      }
      if (!accepted)
        throw Error("localize: the first scan does not match the map around the start pose (best: " +
                    std::to_string(static_cast<int>(100 * match.inlier_ratio)) + " % of its points on the map, " +
                    std::to_string(static_cast<int>(100 * params.min_inlier_ratio)) +
                    " % needed); is the start in the map's frame?");
      if (match.inlier_ratio - start_report.runner_up_inlier_ratio < kMinStartMargin)
        throw Error("localize: the start is ambiguous: " + std::to_string(static_cast<int>(100 * match.inlier_ratio)) +
                    " % of the first scan's points on the map at the best place, " +
                    std::to_string(static_cast<int>(100 * start_report.runner_up_inlier_ratio)) +
                    " % at another; give a guess (--init X,Y,Z,YAW_DEG)");
      moveWindow(match.aligned.motion.translation().cast<float>());
    } else {
      moveWindow(predicted.translation().cast<float>());
      match = track(source, predicted);
      accepted = acceptable(match, predicted, true);
      if (!accepted && bridged_in_a_row >= params.lost_after &&
          (bridged_in_a_row - params.lost_after) % kLostSearchEvery == 0) {
        match = acquire(source, predicted, params.acquire_yaw_deg);
        accepted = acceptable(match, predicted, false);
      }
    }
    const Pose previous = has_pose ? pose : predicted;
    if (accepted) {
      pose = match.aligned.motion;
      bridged_in_a_row = 0;
    } else {
      pose = predicted;
      ++bridged_in_a_row;
      out.flag = bridged_in_a_row > params.lost_after ? "lost" : "bridged";
    }
    pose.linear() = Eigen::Quaterniond(pose.linear()).normalized().toRotationMatrix();
    has_pose = true;
    last_timestamp = timestamp;
    last_motion = motion;

    out.pose = pose;
    FrameRegistration& r = out.map_match;
    r.motion = previous.inverse() * pose;
    r.fitness = match.aligned.mean_squared_distance;
    r.inlier_ratio = match.inlier_ratio;
    r.iterations = match.aligned.iterations;
    r.converged = match.aligned.converged;
    r.points_in = cloud.size();
    r.points_used = source.size();
    r.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
    return out;
  }
};

MapLocalizer::MapLocalizer(const PriorMap& map, const LocalizationParams& params, const json& odometry_params,
                           const PlausibilityLimits& odometry_limits)
    : impl_(std::make_unique<Impl>(map, params, odometry_params, odometry_limits)) {}

MapLocalizer::~MapLocalizer() = default;

LocalizedFrame MapLocalizer::localize(const PointCloud& scan, double timestamp, const std::optional<Pose>& start) {
  return impl_->localize(scan, timestamp, start ? std::vector<Pose>{*start} : std::vector<Pose>{},
                         impl_->params.acquire_yaw_deg);
}

LocalizedFrame MapLocalizer::start(const PointCloud& scan, double timestamp, const std::vector<Pose>& hypotheses) {
  if (hypotheses.empty()) throw Error("localize: no start hypothesis for the first scan");
  return impl_->localize(scan, timestamp, hypotheses, impl_->params.acquire_yaw_deg);
}

const MapLocalizer::StartReport& MapLocalizer::startReport() const { return impl_->start_report; }

json MapLocalizer::parameters() const {
  return {{"localize", impl_->params.toJson()}, {"lidarloc", impl_->odometry->parameters()}};
}

std::size_t MapLocalizer::mapMemory() const {
  std::size_t bytes = impl_->track_map.memoryBytes() + impl_->tiles.memoryBytes();
  return bytes;
}

// ---------------------------------------------------------------- a recording
MethodRun localizeRecording(const Recording& recording, const PriorMap& map, const LocalizeOptions& options) {
  if (recording.size() == 0 || recording.info(0).scan_path.empty())
    throw InputError(recording.root(), "has no scans to localize (poses only)");
  Pose start = options.start.guess;
  if (options.start.kind == LocalizationStart::Kind::GroundTruth) {
    if (!recording.info(0).ground_truth)
      throw InputError(recording.root(),
                       "--init gt needs a ground-truth pose of the first frame, and it has none "
                       "(give a guess: --init X,Y,Z,YAW_DEG, or --init global)");
    start = *recording.info(0).ground_truth;
  }
  MapLocalizer localizer(map, options.params, options.odometry_params, options.odometry_limits);
  const std::size_t frames = options.max_frames ? std::min(options.max_frames, recording.size()) : recording.size();

  MethodRun run;
  run.method = "localize";
  double global_ms = 0;
  std::size_t places = 0;
  Progress progress("localizing", frames);
  ScanReadAhead scans(recording, frames);
  for (std::size_t i = 0; i < frames; ++i) {
    throwIfInterrupted();
    const Frame frame = scans.next();
    LocalizedFrame localized;
    if (i > 0) {
      localized = localizer.localize(frame.cloud, frame.info.timestamp);
    } else if (options.start.kind == LocalizationStart::Kind::Global) {
      const auto search_begin = std::chrono::steady_clock::now();
      const GlobalSearch search(map);
      std::vector<Pose> hypotheses;
      for (const GlobalSearch::Candidate& c : search.candidates(frame.cloud, kGlobalStartCandidates))
        hypotheses.push_back(c.pose);
      if (hypotheses.empty())
        throw InputError(frame.info.scan_path, "--init global: the scan shows no walls to search the map with");
      localized = localizer.start(frame.cloud, frame.info.timestamp, hypotheses);
      global_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - search_begin).count();
      places = search.places();
    } else {
      localized = localizer.localize(frame.cloud, frame.info.timestamp, start);
    }
    FrameRecord record;
    record.index = i;
    record.id = frame.info.id;
    record.timestamp = frame.info.timestamp;
    record.registration = localized.map_match;
    record.motion = localized.map_match.motion;
    record.flagged = !localized.flag.empty();
    record.reason = localized.flag;
    run.poses.push_back(localized.pose);
    run.frames.push_back(std::move(record));
    progress.advance();
  }
  progress.finish();
  run.parameters = localizer.parameters();
  run.parameters["map_memory_bytes"] = localizer.mapMemory();
  const MapLocalizer::StartReport& report = localizer.startReport();
  json start_json = {{"kind", startKindName(options.start.kind)},
                     {"hypotheses", report.hypotheses},
                     {"inlier_ratio", report.inlier_ratio},
                     {"runner_up_inlier_ratio", report.runner_up_inlier_ratio}};
  if (options.start.kind == LocalizationStart::Kind::Global)
    start_json.update({{"method", "range-profile place search + registration"}, {"places", places}, {"ms", global_ms}});
  run.parameters["start"] = start_json;
  return run;
}

}  // namespace lidarloc
