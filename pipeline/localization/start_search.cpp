#include "pipeline/localization/start_search.h"

#include <algorithm>
#include <numeric>

#include "pipeline/common/atomic_output.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc {
namespace {

// Heading hypotheses around a guess are this far apart [deg].
constexpr double kHeadingStepDeg = 5.0;
// Many hypotheses: the first pass aligns the scan's points within this radius [m] of the
// sensor, and the best this many distinct places are verified in full.
constexpr double kNearRadius = 50.0;
constexpr std::size_t kVerifiedPlaces = 3;
// [m] points this far above the scan's ground score the first pass and the
// verification (the ground matches anywhere).
constexpr float kStructureAboveGround = 1.0f;

Pose yawedAboutOrigin(const Pose& pose, double yaw) {
  Pose out = pose;
  out.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
  return out;
}

std::vector<double> headingOffsets(double yaw_range_deg) {
  std::vector<double> yaws = {0};
  for (double y = kHeadingStepDeg; y <= yaw_range_deg + 1e-9; y += kHeadingStepDeg) {
    yaws.push_back(y);
    yaws.push_back(-y);
  }
  return yaws;
}

}  // namespace

MapMatch StartSearch::headingsAroundGuess(const std::vector<Eigen::Vector3f>& source,
                                          const std::vector<Eigen::Vector3f>& scored, const Pose& guess,
                                          double yaw_range_deg, const odometry::LocalMap& fine_map,
                                          float radius) const {
  odometry::LocalMap coarse_map(static_cast<float>(params_.acquire_voxel), params_.map_points_per_voxel);
  MapTiles::Loaded coarse_tiles;
  tiles_.update(guess.translation().cast<float>(), radius, coarse_map, coarse_tiles);
  MapMatch best;
  bool found = false;
  for (double yaw : headingOffsets(yaw_range_deg)) {
    throwIfInterrupted();
    MapMatch m = matcher_.align(source, yawedAboutOrigin(guess, yaw * kRadiansPerDegree),
                                {{&coarse_map, params_.acquire_distance},
                                 {&coarse_map, params_.acquire_distance / 2},
                                 {&fine_map, params_.tracking_distance},
                                 {&fine_map, params_.fine_distance}},
                                kFineKernelPerDistance * params_.fine_distance);
    matcher_.assess(scored, m, fine_map, params_.inlier_distance, params_.fine_distance);
    const bool better = m.aligned.converged ? !best.aligned.converged || m.inlier_ratio > best.inlier_ratio
                                            : !best.aligned.converged && (!found || m.inlier_ratio > best.inlier_ratio);
    if (better) best = m;
    found = true;
  }
  return best;
}

MapMatch StartSearch::firstPass(const std::vector<Eigen::Vector3f>& near_source,
                                const std::vector<Eigen::Vector3f>& structure, const Pose& hypothesis) const {
  throwIfInterrupted();
  odometry::LocalMap coarse_map(static_cast<float>(params_.acquire_voxel), params_.map_points_per_voxel);
  MapTiles::Loaded coarse_tiles;
  tiles_.update(hypothesis.translation().cast<float>(), static_cast<float>(kNearRadius + kMapTileSize), coarse_map,
                coarse_tiles);
  MapMatch m = matcher_.align(near_source, hypothesis,
                              {{&coarse_map, params_.acquire_distance}, {&coarse_map, params_.acquire_distance / 2}},
                              kKernelPerDistance * params_.acquire_distance / 2);
  if (m.aligned.converged)
    matcher_.assess(structure, m, coarse_map, params_.inlier_distance, params_.acquire_distance / 2);
  return m;
}

MapMatch StartSearch::verifyPlace(const std::vector<Eigen::Vector3f>& near_source,
                                  const std::vector<Eigen::Vector3f>& structure, const Pose& place) const {
  const auto radius = static_cast<float>(kNearRadius + kMapTileSize);
  odometry::LocalMap fine_map(static_cast<float>(params_.map_voxel), params_.map_points_per_voxel);
  MapTiles::Loaded fine_tiles;
  tiles_.update(place.translation().cast<float>(), radius, fine_map, fine_tiles);
  return headingsAroundGuess(near_source, structure, place, 0, fine_map, radius);
}

std::vector<MapMatch> StartSearch::amongHypotheses(const std::vector<Eigen::Vector3f>& source,
                                                   const std::vector<Pose>& hypotheses) const {
  std::vector<Eigen::Vector3f> near_source, structure;
  std::vector<float> heights;
  for (const Eigen::Vector3f& p : source)
    if (p.head<2>().norm() <= kNearRadius) near_source.push_back(p), heights.push_back(p.z());
  if (near_source.empty()) return {MapMatch{}};
  // The ground: the lowest tenth of the points, give or take a metre.
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 10, heights.end());
  const float ground = heights[heights.size() / 10];
  for (const Eigen::Vector3f& p : near_source)
    if (p.z() > ground + kStructureAboveGround) structure.push_back(p);
  std::vector<MapMatch> first;
  for (const Pose& hypothesis : hypotheses) first.push_back(firstPass(near_source, structure, hypothesis));
  std::vector<std::size_t> order(first.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return first[a].inlier_ratio > first[b].inlier_ratio; });
  std::vector<MapMatch> verified;
  std::vector<Eigen::Vector3d> places;
  for (std::size_t i : order) {
    if (verified.size() == kVerifiedPlaces || !first[i].aligned.converged) break;
    const Eigen::Vector3d place = first[i].aligned.motion.translation();
    if (std::any_of(places.begin(), places.end(),
                    [&](const Eigen::Vector3d& q) { return (q - place).norm() <= kDistinctPlaces; }))
      continue;
    places.push_back(place);
    verified.push_back(verifyPlace(near_source, structure, first[i].aligned.motion));
  }
  // A start is only as certain as it is unlike the other places: when every
  // hypothesis was pulled into one place, hypotheses that began elsewhere are
  // verified from where they began until one ends at another place.
  std::size_t tried = 0;
  for (std::size_t i = 0; i < hypotheses.size() && places.size() == 1 && tried < kVerifiedPlaces; ++i) {
    if ((hypotheses[i].translation() - places.front()).norm() <= kDistinctPlaces) continue;
    ++tried;
    MapMatch m = verifyPlace(near_source, structure, hypotheses[i]);
    if ((m.aligned.motion.translation() - places.front()).norm() > kDistinctPlaces) {
      places.push_back(m.aligned.motion.translation());
      verified.push_back(m);
    }
  }
  return verified.empty() ? std::vector<MapMatch>{MapMatch{}} : verified;
}

}  // namespace lidarloc
