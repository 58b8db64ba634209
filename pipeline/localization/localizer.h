#pragma once
// Localization in a prior map (prior_map.h): where is the vehicle now, in the map's
// frame, with an error that does not grow with the distance driven.
//
// Per scan: lidarloc's odometry (registration/odometry) predicts the motion since the
// last scan; the scan, deskewed with that motion, is aligned to the map from the
// predicted pose (robust point-to-plane Gauss-Newton, coarse then fine). The alignment
// is accepted when it converged, enough of the scan lies on the map, and it corrects
// the prediction by a plausible amount. Otherwise the odometry's prediction bridges
// the frame (flagged "bridged"); after `lost_after` bridged frames in a row the track
// counts as lost (flagged "lost") and every 5th frame tries to reacquire the map
// around the predicted pose with the wide search of the start.
//
// The start: the first ground-truth pose, a guess (metres and degrees off) refined by
// a coarse-to-fine search over the map around it, or no prior at all: candidates of a
// place search over the whole map (global_search.h), each refined the same way; the
// winner must match clearly better than any other place.
#include <cstddef>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/localization_params.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/registration.h"
#include "pipeline/registration/runner.h"

namespace lidarloc {

struct LocalizedFrame {
  Pose pose = Pose::Identity();  // sensor pose in the map frame
  // The alignment to the map (fitness, inliers, iterations), the motion from the
  // previous frame's pose and the frame's time.
  FrameRegistration map_match;
  std::string flag;  // "", "bridged", "lost"
};

class MapLocalizer {
 public:
  // odometry_params: the "lidarloc" section (the odometry that predicts and bridges).
  MapLocalizer(const PriorMap& map, const LocalizationParams& params, const nlohmann::json& odometry_params,
               const PlausibilityLimits& odometry_limits);
  ~MapLocalizer();
  MapLocalizer(const MapLocalizer&) = delete;
  MapLocalizer& operator=(const MapLocalizer&) = delete;

  // The first scan needs a start pose (a guess or the truth); later ones predict it.
  LocalizedFrame localize(const PointCloud& scan, double timestamp, const std::optional<Pose>& start = std::nullopt);
  // The first scan from several hypotheses: each aligned coarsely (the scan's part
  // within 50 m, scored on what stands above the ground), the best three distinct
  // places verified in full; the one that matches best wins. One hypothesis is
  // searched like a guess.
  LocalizedFrame start(const PointCloud& scan, double timestamp, const std::vector<Pose>& hypotheses);
  // How certain the start was: the winner's inlier ratio against the best one of a
  // hypothesis that ended elsewhere (0 when none did).
  struct StartReport {
    std::size_t hypotheses = 0;
    double inlier_ratio = 0;
    double runner_up_inlier_ratio = 0;
  };
  const StartReport& startReport() const;
  nlohmann::json parameters() const;
  // Memory of the map's search structures [bytes].
  std::size_t mapMemory() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct LocalizeOptions {
  LocalizationParams params;
  nlohmann::json odometry_params;
  PlausibilityLimits odometry_limits;
  LocalizationStart start;
  std::size_t max_frames = 0;  // 0: all
};

// Localizes every frame of the recording (progress on stderr); the result is a run
// named "localize" in the format of `lidarloc run` (poses in the map frame), for
// ResultFolders. Throws Error when the start needs ground truth the recording lacks.
MethodRun localizeRecording(const Recording& recording, const PriorMap& map, const LocalizeOptions& options);

}  // namespace lidarloc
