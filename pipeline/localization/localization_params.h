#pragma once
// What localize is given: its parameters and how the first scan starts.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/geometry/pose.h"

namespace lidarloc {

// The "localize" section of assets/config/registration.json, where each is documented
// and its default is given (the only place it is: fill this from there).
struct LocalizationParams {
  double min_range{};
  double max_range{};
  double map_voxel{};
  int map_points_per_voxel{};
  double source_voxel{};
  double tracking_distance{};
  double fine_distance{};
  int max_iterations{};
  double convergence{};
  double inlier_distance{};
  double min_inlier_ratio{};
  double min_constraint{};
  double max_correction_m{};
  double max_correction_deg{};
  int lost_after{};
  double acquire_voxel{};
  double acquire_distance{};
  double acquire_yaw_deg{};

  // From the merged parameters; errors name the key.
  static LocalizationParams fromParameters(const nlohmann::json& params);
  nlohmann::json toJson() const;
};

// The global start takes this many candidates of the place search (see start()).
inline constexpr std::size_t kGlobalStartCandidates = 32;

struct LocalizationStart {
  // GroundTruth: the first ground-truth pose; Guess: `guess`, searched around; Global:
  // no prior, candidates from a place search over the whole map (global_search.h).
  enum class Kind { GroundTruth, Guess, Global } kind = Kind::GroundTruth;
  Pose guess = Pose::Identity();  // Kind::Guess: sensor pose in the map frame
};
// "gt", "global" or "X,Y,Z,YAW_DEG" (sensor position in the map frame, heading in
// degrees counter-clockwise from x); Error saying what is wrong otherwise (the caller
// names where the text came from).
LocalizationStart parseLocalizationStart(const std::string& text);
const char* startKindName(LocalizationStart::Kind kind);

}  // namespace lidarloc
