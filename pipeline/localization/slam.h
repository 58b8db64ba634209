#pragma once
// `lidarloc slam`: loop closure and pose-graph optimization over the lidarloc odometry,
// in one pass after the drive (the whole trajectory is known when loops are searched,
// so every revisit is found, and the graph is solved once).
//
// Keyframes every few metres of the odometry's path. Each gets a Scan Context
// descriptor (Kim and Kim, IROS 2018: the highest point per ring and sector around the
// sensor) of its own scan. A keyframe every `query_spacing` metres looks for an
// earlier keyframe that is far behind it along the path (`min_loop_travel`) but near
// it by the odometry, within the drift the odometry may have gathered since
// (`loop_search_fraction` of the travel between them). The candidate with the most
// similar descriptor is verified by registration: the query's submap (its scan and
// its neighbours') aligned to the candidate's with localize's matcher and its rules
// (inlier share, constraint in the weakest direction), and refused as ambiguous when
// the best candidate at another place (`distinct_place` away) fits nearly as well,
// somewhere else. Accepted loops and the
// odometry's motions between keyframes make a pose graph, solved with Ceres (Cauchy
// loss on the loop edges); every frame then takes its keyframes' correction.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/localization_params.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/runner.h"
#include "pipeline/results/loops_csv.h"

namespace lidarloc {

struct SlamOptions {
  double keyframe_spacing = 2.0;   // [m] of odometry path between keyframes
  int submap_frames = 2;           // frames each side of a keyframe in its submap
  double descriptor_range = 60.0;  // [m]
  int rings = 20, sectors = 60;
  double sensor_height = 2.0;              // [m] added to heights, so that the ground counts
  double max_descriptor_distance = 0.35;   // 0..1 (cosine distance)
  double min_loop_travel = 50.0;           // [m] along the path between the two keyframes
  double loop_search_fraction = 0.05;      // of that travel
  double min_loop_search = 8.0;            // [m]
  double query_spacing = 6.0;              // [m] between keyframes that look for a loop
  double ambiguity_margin = 0.15;          // inlier share a distinct runner-up must stay below by
  double distinct_place = 10.0;            // [m] the runner-up candidate lies this far from the winner
  double distinct_solution = 2.0;          // [m] two alignments this far apart are two places
  double odometry_sigma_m = 0.02;          // [m] per odometry edge, plus:
  double odometry_sigma_per_m = 0.01;      // per metre of the edge
  double odometry_sigma_deg = 0.05;        // [deg] per odometry edge, plus:
  double odometry_sigma_deg_per_m = 0.02;  // per metre of the edge
  double loop_sigma_m = 0.05, loop_sigma_deg = 0.2;
};

// A row of loops.csv (query_frame and match_frame: frame indices of the odometry run),
// with the measured pose whose parts the row holds.
struct LoopCandidate : results::LoopRow {
  Pose relative = Pose::Identity();  // query keyframe in the match keyframe's frame, measured
  void setRelative(const Pose& measured);
};

struct SlamResult {
  std::vector<Pose> poses;             // per frame of the odometry run
  std::vector<std::size_t> keyframes;  // frame indices
  std::vector<LoopCandidate> loops;
  std::size_t accepted = 0;
  double search_seconds = 0, optimize_seconds = 0;
  int solver_iterations = 0;
  double initial_cost = 0, final_cost = 0;
  nlohmann::json toJson(const SlamOptions& options) const;
  std::string loopsCsv() const;
};

// Loops of an odometry run over the recording and the optimized trajectory.
SlamResult closeLoops(const Recording& recording, const MethodRun& odometry, const LocalizationParams& params,
                      const SlamOptions& options);

}  // namespace lidarloc
