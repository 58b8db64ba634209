#include "pipeline/localization/localizer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <vector>

#include "pipeline/common/error.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/localization/map_match.h"
#include "pipeline/localization/map_tiles.h"
#include "pipeline/localization/start_search.h"
#include "pipeline/registration/odometry/downsampling.h"
#include "pipeline/registration/odometry/lidarloc_odometry.h"
#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/registration/odometry/scan_to_map.h"

namespace lidarloc {
using nlohmann::json;
namespace {

// A start is taken only when its inlier ratio beats that of any other place by this
// much (right global starts win by 0.3 or more; wrong ones by a few hundredths).
constexpr double kMinStartMargin = 0.15;
// A lost track searches the map around its prediction every this many frames (the
// search costs several times a tracked frame).
constexpr int kLostSearchEvery = 5;

}  // namespace

struct MapLocalizer::Impl {
  LocalizationParams params;
  PlausibilityLimits limits;
  std::unique_ptr<Registration> odometry;
  MapTiles tiles;
  MapMatcher matcher;
  StartSearch start_search;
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
        tiles(prior.cloud, kMapTileSize),
        matcher(params),
        start_search(tiles, params, matcher),
        track_map(static_cast<float>(p.map_voxel), p.map_points_per_voxel) {
    const auto source = static_cast<float>(p.source_voxel);
    downsampling = {static_cast<float>(p.min_range), static_cast<float>(p.max_range), source / 3, source};
  }

  // The loaded part of the map covers the sensor's range around the vehicle; it moves
  // when the vehicle has moved half a tile.
  float windowRadius() const { return static_cast<float>(params.max_range + kMapTileSize); }
  void moveWindow(const Eigen::Vector3f& position) {
    if (window_centre && (position - *window_centre).head<2>().norm() < kMapTileSize / 2) return;
    tiles.update(position, windowRadius(), track_map, track_tiles);
    window_centre = position;
  }

  // Against the tracking map, from the prediction: the tracking stages, the fine
  // assessment.
  MapMatch track(const std::vector<Eigen::Vector3f>& source, const Pose& predicted) const {
    MapMatch m =
        matcher.align(source, predicted, {{&track_map, params.tracking_distance}, {&track_map, params.fine_distance}},
                      kFineKernelPerDistance * params.fine_distance);
    matcher.assess(source, m, track_map, params.inlier_distance, params.fine_distance);
    return m;
  }

  // The start from a guess, or a lost track's search around its prediction: headings
  // within yaw_range_deg, in the tracking window moved there.
  MapMatch searchAround(const std::vector<Eigen::Vector3f>& source, const Pose& guess, double yaw_range_deg) {
    moveWindow(guess.translation().cast<float>());
    return start_search.headingsAroundGuess(source, source, guess, yaw_range_deg, track_map, windowRadius());
  }

  // The first scan's matches: one around a single guess, else one a place verified
  // among the hypotheses.
  std::vector<MapMatch> startMatches(const std::vector<Eigen::Vector3f>& source, const std::vector<Pose>& starts,
                                     double yaw_range_deg) {
    if (starts.size() == 1) return {searchAround(source, starts.front(), yaw_range_deg)};
    return start_search.amongHypotheses(source, starts);
  }

  bool acceptable(const MapMatch& m, const Pose& predicted, bool check_correction) const {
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

  // starts: the first scan's hypotheses (see startMatches; the best match wins); empty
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
    MapMatch match;
    bool accepted = false;
    if (!has_pose) {
      start_report = StartReport{};
      start_report.hypotheses = starts.size();
      const std::vector<MapMatch> matches = startMatches(source, starts, yaw_range_deg);
      std::size_t best = 0;
      for (std::size_t i = 1; i < matches.size(); ++i)
        if (matches[i].aligned.converged && matches[i].inlier_ratio > matches[best].inlier_ratio) best = i;
      match = matches[best];
      // Many hypotheses: the first frame's motion is measured from the place found.
      if (starts.size() > 1 && match.aligned.converged) predicted = match.aligned.motion;
      accepted = acceptable(match, predicted, false);
      start_report.inlier_ratio = match.inlier_ratio;
      // The runner-up elsewhere: a start is only as certain as it is unlike the others.
      for (const MapMatch& m : matches)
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
        match = searchAround(source, predicted, params.acquire_yaw_deg);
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

}  // namespace lidarloc
