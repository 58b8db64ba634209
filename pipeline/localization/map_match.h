#pragma once
// How a scan is aligned to, and judged against, the prior map: shared by the tracking of
// every frame and the start search. Internal to the localization library.
#include <Eigen/Core>
#include <utility>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/localization_params.h"
#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/scan_to_map.h"

namespace lidarloc {

// Kernel scale per metre of correspondence distance: wide stages pull the scan in,
// the fine stage weighs down what is not on the map's surfaces.
inline constexpr double kKernelPerDistance = 1.0 / 3.0;
inline constexpr double kFineKernelPerDistance = 0.2;

struct MapMatch {
  odometry::AlignmentResult aligned;  // motion: the pose in the map frame
  double inlier_ratio = 0;
  double constraint = 0;  // see MapMatcher::assess()
};

class MapMatcher {
 public:
  explicit MapMatcher(const LocalizationParams& params) : params_(params) {}

  // A stage: the map aligned to, and the correspondence distance [m].
  using Stage = std::pair<const odometry::LocalMap*, double>;
  // Coarse-to-fine alignment of the source from a start pose, through stages of
  // decreasing correspondence distance; the last one with fine_kernel.
  MapMatch align(const std::vector<Eigen::Vector3f>& source, const Pose& start, const std::vector<Stage>& stages,
                 double fine_kernel) const;

  // How well the scan sits on `map` at the match's pose. inlier_ratio: the share of its
  // points on the map's surfaces (within inlier_distance of the plane where the map is
  // planar, within a few times that of the nearest map point elsewhere: poles,
  // corners, vegetation), each searched within search_distance. constraint: how well
  // those points pin the position down in its weakest horizontal direction, from 0
  // (ground alone, or walls of one direction only) to 1/2 (surfaces facing every way),
  // so that a scan of the road alone is not mistaken for a match.
  void assess(const std::vector<Eigen::Vector3f>& source, MapMatch& match, const odometry::LocalMap& map,
              double inlier_distance, double search_distance) const;

 private:
  const LocalizationParams& params_;
};

}  // namespace lidarloc
