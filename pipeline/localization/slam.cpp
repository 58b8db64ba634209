#include "pipeline/localization/slam.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/localization/map_match.h"
#include "pipeline/registration/odometry/downsampling.h"
#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/results/loops_csv.h"

namespace lidarloc {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// The highest point (above the ground, roughly) per ring and sector around the sensor.
struct ScanContext {
  int rings = 0, sectors = 0;
  std::vector<float> cells;  // ring-major
  float at(int ring, int sector) const { return cells[static_cast<std::size_t>(ring) * sectors + sector]; }
};

ScanContext scanContext(const PointCloud& scan, const SlamOptions& o) {
  ScanContext c{o.rings, o.sectors, std::vector<float>(static_cast<std::size_t>(o.rings) * o.sectors, 0.f)};
  const double ring_size = o.descriptor_range / o.rings, sector_size = 2 * M_PI / o.sectors;
  for (const Eigen::Vector3f& p : scan.points) {
    const double r = std::hypot(p.x(), p.y());
    if (!(r > 1.0 && r < o.descriptor_range) || !p.allFinite()) continue;
    const int ring = std::min(o.rings - 1, static_cast<int>(r / ring_size));
    const int sector = std::min(o.sectors - 1, static_cast<int>((std::atan2(p.y(), p.x()) + M_PI) / sector_size));
    float& cell = c.cells[static_cast<std::size_t>(ring) * o.sectors + sector];
    cell = std::max(cell, static_cast<float>(std::max(0.0, p.z() + o.sensor_height)));
  }
  return c;
}

// Scan Context's distance: the mean cosine distance of the sectors' ring columns, at
// the best circular shift of sectors (which also gives the heading change).
std::pair<double, int> descriptorDistance(const ScanContext& a, const ScanContext& b) {
  double best = 1;
  int best_shift = 0;
  for (int shift = 0; shift < a.sectors; ++shift) {
    double sum = 0;
    int used = 0;
    for (int s = 0; s < a.sectors; ++s) {
      const int t = (s + shift) % a.sectors;
      double dot = 0, na = 0, nb = 0;
      for (int r = 0; r < a.rings; ++r) {
        const double x = a.at(r, s), y = b.at(r, t);
        dot += x * y, na += x * x, nb += y * y;
      }
      if (na == 0 || nb == 0) continue;
      sum += 1 - dot / std::sqrt(na * nb);
      ++used;
    }
    const double distance = used ? sum / used : 1;
    if (distance < best) best = distance, best_shift = shift;
  }
  return {best, best_shift};
}

// What a submap is for: a query's points are registered, at localize's source voxel
// (as it registers a scan); a candidate's are the map they are registered to, at a
// third of it.
enum class SubmapRole { Query, Map };

// A keyframe's scan and its neighbours', in the keyframe's sensor frame by the
// odometry, downsampled for its role.
std::vector<Eigen::Vector3f> submap(const Recording& recording, const MethodRun& odometry, std::size_t keyframe,
                                    const LocalizationParams& params, const SlamOptions& o, SubmapRole role) {
  odometry::ScanDownsampler downsampler;
  odometry::DownsampledScan scan;
  const auto voxel = static_cast<float>(params.source_voxel);
  const odometry::ScanDownsampler::Settings settings{static_cast<float>(params.min_range),
                                                     static_cast<float>(params.max_range), voxel / 3, voxel};
  std::vector<Eigen::Vector3f> points;
  const Pose to_keyframe = odometry.poses[keyframe].inverse();
  const std::size_t first = keyframe >= static_cast<std::size_t>(o.submap_frames) ? keyframe - o.submap_frames : 0;
  const std::size_t last = std::min(odometry.poses.size() - 1, keyframe + o.submap_frames);
  odometry::SweepDeskewer deskewer;
  std::vector<Eigen::Vector3f> deskewed;
  for (std::size_t f = first; f <= last; ++f) {
    const Frame frame = recording.load(f * odometry.every);
    downsampler.downsample(frame.cloud, settings, scan);
    // A sweep's points, each taken at its own time, into the frame at the scan's
    // timestamp, with the odometry's velocity there.
    const bool query = role == SubmapRole::Query;
    const std::vector<Eigen::Vector3f>& points_of = query ? scan.coarse : scan.fine;
    const std::vector<float>& times_of = query ? scan.coarse_time : scan.fine_time;
    const std::vector<Eigen::Vector3f>* source = &points_of;
    const std::size_t before = f > 0 ? f - 1 : f, after = f > 0 ? f : std::min(f + 1, odometry.poses.size() - 1);
    const double dt =
        recording.info(after * odometry.every).timestamp - recording.info(before * odometry.every).timestamp;
    if (!times_of.empty() && after != before && dt > 0) {
      deskewer.deskew(points_of, times_of,
                      odometry::se3Log(odometry.poses[before].inverse() * odometry.poses[after]) / dt, deskewed);
      source = &deskewed;
    }
    const Eigen::Isometry3f to = (to_keyframe * odometry.poses[f]).cast<float>();
    for (const Eigen::Vector3f& p : *source) points.push_back(to * p);
  }
  return points;
}

struct Verification {
  MapMatch match;
  Pose relative = Pose::Identity();  // the query in the match's frame
};

// The query's submap aligned to the candidate's, from the odometry's relative pose and
// from the descriptor's heading with no translation; the better assessed wins.
Verification verify(const std::vector<Eigen::Vector3f>& query, const std::vector<Eigen::Vector3f>& candidate,
                    const Pose& odometry_relative, double descriptor_yaw, const LocalizationParams& params) {
  const MapMatcher matcher(params);
  odometry::LocalMap coarse(static_cast<float>(params.acquire_voxel), params.map_points_per_voxel);
  odometry::LocalMap fine(static_cast<float>(params.map_voxel), params.map_points_per_voxel);
  coarse.add(candidate);
  fine.add(candidate);
  Pose yawed = Pose::Identity();
  yawed.linear() = Eigen::AngleAxisd(descriptor_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::optional<Verification> best;
  for (const Pose& start : {odometry_relative, yawed}) {
    MapMatch m = matcher.align(
        query, start,
        {{&coarse, params.acquire_distance}, {&fine, params.tracking_distance}, {&fine, params.fine_distance}},
        kFineKernelPerDistance * params.fine_distance);
    matcher.assess(query, m, fine, params.inlier_distance, params.fine_distance);
    if (!m.aligned.converged || !m.aligned.motion.matrix().allFinite()) continue;
    if (!best || m.inlier_ratio > best->match.inlier_ratio) best = Verification{m, m.aligned.motion};
  }
  if (!best) return {};
  return *best;
}

// The error of an edge: the measured relative pose against the one of its two nodes,
// as translation and rotation vectors over their standard deviations.
struct EdgeError {
  EdgeError(const Pose& measured, double sigma_m, double sigma_rad)
      : t(measured.translation()), q(measured.linear()), w_t(1 / sigma_m), w_r(1 / sigma_rad) {}
  template <typename T>
  bool operator()(const T* ta, const T* qa, const T* tb, const T* qb, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> pa(ta), pb(tb);
    const Eigen::Map<const Eigen::Quaternion<T>> ra(qa), rb(qb);
    const Eigen::Quaternion<T> ra_inverse = ra.conjugate();
    const Eigen::Matrix<T, 3, 1> t_ab = ra_inverse * (pb - pa);
    const Eigen::Quaternion<T> q_error = q.template cast<T>().conjugate() * (ra_inverse * rb);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r.template head<3>() = T(w_t) * (t_ab - t.template cast<T>());
    r.template tail<3>() = T(2 * w_r) * q_error.vec();
    return true;
  }
  Eigen::Vector3d t;
  Eigen::Quaterniond q;
  double w_t, w_r;
};

// The odometry run, its keyframes and their descriptors: what the loop search works on.
struct LoopSearch {
  const Recording& recording;
  const MethodRun& odometry;
  const LocalizationParams& params;
  const SlamOptions& o;
  std::vector<double> travel;     // [m] along the odometry's path, per frame
  std::vector<std::size_t> keys;  // keyframes: frame indices
  std::vector<ScanContext> descriptors;

  const Pose& pose(std::size_t frame) const { return odometry.poses[frame]; }
  std::vector<Eigen::Vector3f> submapOf(std::size_t frame, SubmapRole role) const {
    return submap(recording, odometry, frame, params, o, role);
  }
  // The query's sector s lies at the candidate's sector s + shift: the query's heading there.
  double headingOf(int shift) const { return 2 * M_PI * shift / o.sectors; }
};

LoopSearch keyframesOf(const Recording& recording, const MethodRun& odometry, const LocalizationParams& params,
                       const SlamOptions& o) {
  LoopSearch s{recording, odometry, params, o, {0}, {0}, {}};
  const std::vector<Pose>& poses = odometry.poses;
  for (std::size_t f = 1; f < poses.size(); ++f)
    s.travel.push_back(s.travel.back() + (poses[f].translation() - poses[f - 1].translation()).norm());
  for (std::size_t f = 1; f < poses.size(); ++f)
    if (s.travel[f] - s.travel[s.keys.back()] >= o.keyframe_spacing) s.keys.push_back(f);
  Progress progress("slam: keyframe descriptors", s.keys.size(), "keyframes");
  for (std::size_t k : s.keys) {
    throwIfInterrupted();
    s.descriptors.push_back(scanContext(recording.load(k * odometry.every).cloud, o));
    progress.advance();
  }
  return s;
}

// An earlier keyframe a query may loop to, and its descriptor's distance and shift.
struct LoopOption {
  std::size_t key;
  double distance;
  int shift;
};

// The keyframes far behind keyframe q along the path and near it by the odometry,
// nearest descriptor first.
std::vector<LoopOption> loopOptions(const LoopSearch& s, std::size_t q) {
  const SlamOptions& o = s.o;
  const std::size_t qf = s.keys[q];
  std::vector<LoopOption> options;
  for (std::size_t m = 0; m < q; ++m) {
    const std::size_t mf = s.keys[m];
    const double between = s.travel[qf] - s.travel[mf];
    if (between < o.min_loop_travel) break;
    const double gap = (s.pose(qf).translation() - s.pose(mf).translation()).norm();
    if (gap > std::max(o.min_loop_search, o.loop_search_fraction * between)) continue;
    const auto [distance, shift] = descriptorDistance(s.descriptors[q], s.descriptors[m]);
    options.push_back({m, distance, shift});
  }
  std::sort(options.begin(), options.end(),
            [](const LoopOption& a, const LoopOption& b) { return a.distance < b.distance; });
  return options;
}

// The best option verified by registration, with localize's rules, and refused as
// ambiguous when the best one at another place fits nearly as well somewhere else.
LoopCandidate verifiedLoop(const LoopSearch& s, std::size_t q, const std::vector<LoopOption>& options) {
  const SlamOptions& o = s.o;
  const LocalizationParams& params = s.params;
  const LoopOption& best = options.front();
  const std::size_t qf = s.keys[q], mf = s.keys[best.key];
  LoopCandidate c;
  c.query_frame = qf;
  c.match_frame = mf;
  c.travel = s.travel[qf] - s.travel[mf];
  c.odometry_gap = (s.pose(qf).translation() - s.pose(mf).translation()).norm();
  c.descriptor_distance = best.distance;
  if (best.distance > o.max_descriptor_distance) {
    c.verdict = "descriptor too far";
    return c;
  }
  const std::vector<Eigen::Vector3f> query = s.submapOf(qf, SubmapRole::Query);
  const Verification v = verify(query, s.submapOf(mf, SubmapRole::Map), s.pose(mf).inverse() * s.pose(qf),
                                s.headingOf(best.shift), params);
  c.inlier_ratio = v.match.inlier_ratio;
  c.constraint = v.match.constraint;
  c.setRelative(v.relative);
  if (!v.match.aligned.converged) {
    c.verdict = "alignment did not converge";
  } else if (v.match.inlier_ratio < params.min_inlier_ratio) {
    c.verdict = "too few inliers";
  } else if (v.match.constraint < params.min_constraint) {
    c.verdict = "position unconstrained";
  } else {
    const Pose world = s.pose(mf) * v.relative;
    for (std::size_t k = 1; k < options.size(); ++k) {
      const std::size_t of = s.keys[options[k].key];
      if ((s.pose(of).translation() - s.pose(mf).translation()).norm() < o.distinct_place) continue;
      if (options[k].distance > o.max_descriptor_distance) break;
      const Verification r = verify(query, s.submapOf(of, SubmapRole::Map), s.pose(of).inverse() * s.pose(qf),
                                    s.headingOf(options[k].shift), params);
      // Pulled to the winner's place, it is the same solution.
      if (r.match.aligned.converged &&
          ((s.pose(of) * r.relative).translation() - world.translation()).norm() >= o.distinct_solution)
        c.runner_up_inlier_ratio = r.match.inlier_ratio;
      break;
    }
    if (c.runner_up_inlier_ratio >= 0 && c.inlier_ratio - c.runner_up_inlier_ratio < o.ambiguity_margin)
      c.verdict = "ambiguous";
    else
      c.verdict = "accepted", c.accepted = true;
  }
  return c;
}

// A loop edge of the graph: keyframe indices and the measured pose of b in a's frame.
struct LoopEdge {
  std::size_t a, b;
  Pose measured;
};

// The keyframe poses after the pose graph: a node per keyframe, the odometry between
// neighbours, the loops (Cauchy loss), the first keyframe fixed. The solver's figures
// go into result.
std::vector<Pose> optimizedKeyframes(const std::vector<Pose>& keyframe_poses, const std::vector<LoopEdge>& loops,
                                     const SlamOptions& o, SlamResult& result) {
  const std::size_t n = keyframe_poses.size();
  if (loops.empty()) return keyframe_poses;
  std::vector<Eigen::Vector3d> t(n);
  std::vector<Eigen::Quaterniond> r(n);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = keyframe_poses[k].translation();
    r[k] = Eigen::Quaterniond(keyframe_poses[k].linear()).normalized();
  }
  ceres::Problem problem;
  auto addEdge = [&](std::size_t a, std::size_t b, const Pose& measured, double sigma_m, double sigma_rad,
                     ceres::LossFunction* loss) {
    auto* cost = new ceres::AutoDiffCostFunction<EdgeError, 6, 3, 4, 3, 4>(new EdgeError(measured, sigma_m, sigma_rad));
    problem.AddResidualBlock(cost, loss, t[a].data(), r[a].coeffs().data(), t[b].data(), r[b].coeffs().data());
  };
  for (std::size_t k = 1; k < n; ++k) {
    const Pose measured = keyframe_poses[k - 1].inverse() * keyframe_poses[k];
    const double length = measured.translation().norm();
    addEdge(k - 1, k, measured, o.odometry_sigma_m + o.odometry_sigma_per_m * length,
            (o.odometry_sigma_deg + o.odometry_sigma_deg_per_m * length) * kRadiansPerDegree, nullptr);
  }
  for (const LoopEdge& e : loops)
    addEdge(e.a, e.b, e.measured, o.loop_sigma_m, o.loop_sigma_deg * kRadiansPerDegree, new ceres::CauchyLoss(1.0));
  for (std::size_t k = 0; k < n; ++k) problem.SetManifold(r[k].coeffs().data(), new ceres::EigenQuaternionManifold);
  problem.SetParameterBlockConstant(t[0].data());
  problem.SetParameterBlockConstant(r[0].coeffs().data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE))
    options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  options.max_num_iterations = 100;
  options.num_threads = 2;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) throw Error("slam: the pose graph could not be solved: " + summary.message);
  result.solver_iterations = static_cast<int>(summary.iterations.size());
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  std::vector<Pose> optimized(n);
  for (std::size_t k = 0; k < n; ++k) optimized[k] = makePose(t[k], r[k].normalized());
  return optimized;
}

// Each frame takes the correction of its keyframes, blended between the two around it.
std::vector<Pose> correctedPoses(const std::vector<Pose>& poses, const std::vector<std::size_t>& keys,
                                 const std::vector<Pose>& optimized_keys) {
  std::vector<Pose> out(poses.size());
  std::size_t k = 0;
  for (std::size_t f = 0; f < poses.size(); ++f) {
    while (k + 1 < keys.size() && keys[k + 1] <= f) ++k;
    const Pose here = optimized_keys[k] * poses[keys[k]].inverse();
    Pose correction = here;
    if (k + 1 < keys.size()) {
      const Pose next = optimized_keys[k + 1] * poses[keys[k + 1]].inverse();
      const double s = static_cast<double>(f - keys[k]) / static_cast<double>(keys[k + 1] - keys[k]);
      correction = interpolatePose(here, next, s);
    }
    out[f] = correction * poses[f];
  }
  return out;
}

}  // namespace

SlamResult closeLoops(const Recording& recording, const MethodRun& odometry, const LocalizationParams& params,
                      const SlamOptions& o) {
  if (odometry.poses.empty()) throw Error("slam: the odometry has no poses");
  SlamResult result;
  const auto search_start = Clock::now();
  const LoopSearch search = keyframesOf(recording, odometry, params, o);
  result.keyframes = search.keys;

  // A query keyframe every query_spacing metres of the path (among those with options).
  std::vector<LoopEdge> edges;
  double last_query = -std::numeric_limits<double>::infinity();
  Progress progress("slam: loop search", search.keys.size(), "keyframes");
  for (std::size_t q = 0; q < search.keys.size(); ++q, progress.advance()) {
    throwIfInterrupted();
    if (search.travel[search.keys[q]] - last_query < o.query_spacing) continue;
    const std::vector<LoopOption> options = loopOptions(search, q);
    if (options.empty()) continue;
    last_query = search.travel[search.keys[q]];
    LoopCandidate c = verifiedLoop(search, q, options);
    if (c.accepted) {
      edges.push_back({options.front().key, q, c.relative});
      ++result.accepted;
    }
    result.loops.push_back(std::move(c));
  }
  progress.finish();
  result.search_seconds = secondsSince(search_start);

  const auto optimize_start = Clock::now();
  std::vector<Pose> keyframe_poses;
  for (std::size_t k : search.keys) keyframe_poses.push_back(odometry.poses[k]);
  result.poses = correctedPoses(odometry.poses, search.keys, optimizedKeyframes(keyframe_poses, edges, o, result));
  result.optimize_seconds = secondsSince(optimize_start);
  return result;
}

nlohmann::json SlamResult::toJson(const SlamOptions& o) const {
  std::size_t refused = 0;
  for (const LoopCandidate& c : loops) refused += !c.accepted;
  return {{"mode", "one pass after the drive"},
          {"keyframes", keyframes.size()},
          {"loop_candidates", loops.size()},
          {"loops_accepted", accepted},
          {"loops_refused", refused},
          {"search_seconds", search_seconds},
          {"optimize_seconds", optimize_seconds},
          {"solver", {{"iterations", solver_iterations}, {"initial_cost", initial_cost}, {"final_cost", final_cost}}},
          {"parameters",
           {{"keyframe_spacing_m", o.keyframe_spacing},
            {"submap_frames", o.submap_frames},
            {"descriptor", {{"range_m", o.descriptor_range}, {"rings", o.rings}, {"sectors", o.sectors}}},
            {"max_descriptor_distance", o.max_descriptor_distance},
            {"min_loop_travel_m", o.min_loop_travel},
            {"loop_search_fraction", o.loop_search_fraction},
            {"min_loop_search_m", o.min_loop_search},
            {"query_spacing_m", o.query_spacing},
            {"ambiguity_margin", o.ambiguity_margin},
            {"loop_sigma", {{"m", o.loop_sigma_m}, {"deg", o.loop_sigma_deg}}}}}};
}

void LoopCandidate::setRelative(const Pose& measured) {
  relative = measured;
  x = measured.translation().x();
  y = measured.translation().y();
  z = measured.translation().z();
  yaw_deg = rpyFromRotation(measured.linear()).yaw / kRadiansPerDegree;
}

std::string SlamResult::loopsCsv() const { return results::formatLoopsCsv({loops.begin(), loops.end()}); }

}  // namespace lidarloc
