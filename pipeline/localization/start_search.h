#pragma once
// Where in the prior map the first scan lies, from one guess or from many hypotheses
// (global_search.h's candidates). Internal to the localization library.
#include <Eigen/Core>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/localization_params.h"
#include "pipeline/localization/map_match.h"
#include "pipeline/localization/map_tiles.h"
#include "pipeline/registration/odometry/local_map.h"

namespace lidarloc {

// [m] start hypotheses that end farther apart than this are different places.
inline constexpr double kDistinctPlaces = 2.0;

class StartSearch {
 public:
  StartSearch(const MapTiles& tiles, const LocalizationParams& params, const MapMatcher& matcher)
      : tiles_(tiles), params_(params), matcher_(matcher) {}

  // Headings within yaw_range_deg of the guess, each aligned from far to near (in a
  // coarse map of the guess' surroundings, then in fine_map, which holds the map within
  // radius of the guess) and `scored` assessed in fine_map; the best converged heading
  // wins, else the best of the others, so that a place that does not settle still counts
  // against a start elsewhere.
  MapMatch headingsAroundGuess(const std::vector<Eigen::Vector3f>& source, const std::vector<Eigen::Vector3f>& scored,
                               const Pose& guess, double yaw_range_deg, const odometry::LocalMap& fine_map,
                               float radius) const;

  // Many hypotheses: every one in a cheap first pass, then the best few distinct places
  // verified in full from where the first pass left them. One match a place verified
  // (a Match{} when none converged); the caller takes the best and weighs it against the
  // others.
  std::vector<MapMatch> amongHypotheses(const std::vector<Eigen::Vector3f>& source,
                                        const std::vector<Pose>& hypotheses) const;

 private:
  // The first pass at one hypothesis: the scan's near part aligned in the coarse stages
  // only, against a coarse map of the hypothesis' surroundings, and its structure
  // assessed there. The hypothesis' heading is taken as it is: the place search's is
  // good to a sector.
  MapMatch firstPass(const std::vector<Eigen::Vector3f>& near_source, const std::vector<Eigen::Vector3f>& structure,
                     const Pose& hypothesis) const;
  // A place verified in full: headingsAroundGuess at its own heading only, in a fine
  // map of its own surroundings.
  MapMatch verifyPlace(const std::vector<Eigen::Vector3f>& near_source, const std::vector<Eigen::Vector3f>& structure,
                       const Pose& place) const;

  const MapTiles& tiles_;
  const LocalizationParams& params_;
  const MapMatcher& matcher_;
};

}  // namespace lidarloc
