#include "pipeline/localization/slam.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/common/text_lines.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/localization/map_match.h"
#include "pipeline/registration/odometry/downsampling.h"
#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"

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

// A keyframe's scan and its neighbours', in the keyframe's sensor frame by the
// odometry, downsampled.
std::vector<Eigen::Vector3f> submap(const Recording& recording, const MethodRun& odometry, std::size_t keyframe,
                                    const LocalizationParams& params, const SlamOptions& o) {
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
    const std::vector<Eigen::Vector3f>* source = &scan.fine;
    const std::size_t before = f > 0 ? f - 1 : f, after = f > 0 ? f : std::min(f + 1, odometry.poses.size() - 1);
    const double dt =
        recording.info(after * odometry.every).timestamp - recording.info(before * odometry.every).timestamp;
    if (!scan.fine_time.empty() && after != before && dt > 0) {
      deskewer.deskew(scan.fine, scan.fine_time,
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

}  // namespace

SlamResult closeLoops(const Recording& recording, const MethodRun& odometry, const LocalizationParams& params,
                      const SlamOptions& o) {
  const std::vector<Pose>& poses = odometry.poses;
  if (poses.empty()) throw Error("slam: the odometry has no poses");
  SlamResult result;
  const auto search_start = Clock::now();

  // Keyframes, and the path travelled to each.
  std::vector<double> travel = {0};
  for (std::size_t f = 1; f < poses.size(); ++f)
    travel.push_back(travel.back() + (poses[f].translation() - poses[f - 1].translation()).norm());
  result.keyframes.push_back(0);
  for (std::size_t f = 1; f < poses.size(); ++f)
    if (travel[f] - travel[result.keyframes.back()] >= o.keyframe_spacing) result.keyframes.push_back(f);
  const std::vector<std::size_t>& keys = result.keyframes;

  std::vector<ScanContext> descriptors;
  {
    Progress progress("slam: keyframe descriptors", keys.size(), "keyframes");
    for (std::size_t k : keys) {
      throwIfInterrupted();
      descriptors.push_back(scanContext(recording.load(k * odometry.every).cloud, o));
      progress.advance();
    }
  }

  // Loop candidates: for a query keyframe every query_spacing metres, the earlier
  // keyframes far behind it along the path and near it by the odometry.
  std::vector<std::pair<std::size_t, std::size_t>> loop_edges;  // keyframe indices: match, query
  std::vector<Pose> loop_measurements;
  double last_query = -std::numeric_limits<double>::infinity();
  Progress progress("slam: loop search", keys.size(), "keyframes");
  for (std::size_t q = 0; q < keys.size(); ++q, progress.advance()) {
    throwIfInterrupted();
    const std::size_t qf = keys[q];
    if (travel[qf] - last_query < o.query_spacing) continue;
    struct Option {
      std::size_t key;
      double distance;
      int shift;
    };
    std::vector<Option> options;
    for (std::size_t m = 0; m < q; ++m) {
      const std::size_t mf = keys[m];
      const double between = travel[qf] - travel[mf];
      if (between < o.min_loop_travel) break;
      const double gap = (poses[qf].translation() - poses[mf].translation()).norm();
      if (gap > std::max(o.min_loop_search, o.loop_search_fraction * between)) continue;
      const auto [distance, shift] = descriptorDistance(descriptors[q], descriptors[m]);
      options.push_back({m, distance, shift});
    }
    if (options.empty()) continue;
    last_query = travel[qf];
    std::sort(options.begin(), options.end(), [](const Option& a, const Option& b) { return a.distance < b.distance; });
    const Option& best = options.front();
    const std::size_t mf = keys[best.key];
    LoopCandidate c;
    c.query_frame = qf;
    c.match_frame = mf;
    c.travel = travel[qf] - travel[mf];
    c.odometry_gap = (poses[qf].translation() - poses[mf].translation()).norm();
    c.descriptor_distance = best.distance;
    if (best.distance > o.max_descriptor_distance) {
      c.verdict = "descriptor too far";
      result.loops.push_back(c);
      continue;
    }
    // The query's sector s lies at the candidate's sector s + shift: the query's heading there.
    auto headingOf = [&](int shift) { return 2 * M_PI * shift / o.sectors; };
    const std::vector<Eigen::Vector3f> query = submap(recording, odometry, qf, params, o);
    const Verification v = verify(query, submap(recording, odometry, mf, params, o), poses[mf].inverse() * poses[qf],
                                  headingOf(best.shift), params);
    c.inlier_ratio = v.match.inlier_ratio;
    c.constraint = v.match.constraint;
    c.relative = v.relative;
    if (!v.match.aligned.converged) {
      c.verdict = "alignment did not converge";
    } else if (v.match.inlier_ratio < params.min_inlier_ratio) {
      c.verdict = "too few inliers";
    } else if (v.match.constraint < params.min_constraint) {
      c.verdict = "position unconstrained";
    } else {
      // Another candidate elsewhere (a block alike) that fits nearly as well makes the
      // loop ambiguous.
      const Pose world = poses[mf] * v.relative;
      for (std::size_t k = 1; k < options.size(); ++k) {
        const std::size_t of = keys[options[k].key];
        if ((poses[of].translation() - poses[mf].translation()).norm() < o.distinct_place) continue;
        if (options[k].distance > o.max_descriptor_distance) break;
        const Verification r = verify(query, submap(recording, odometry, of, params, o),
                                      poses[of].inverse() * poses[qf], headingOf(options[k].shift), params);
        // Pulled to the winner's place, it is the same solution.
        if (r.match.aligned.converged &&
            ((poses[of] * r.relative).translation() - world.translation()).norm() >= o.distinct_solution)
          c.runner_up_inlier_ratio = r.match.inlier_ratio;
        break;
      }
      if (c.runner_up_inlier_ratio >= 0 && c.inlier_ratio - c.runner_up_inlier_ratio < o.ambiguity_margin)
        c.verdict = "ambiguous";
      else
        c.verdict = "accepted", c.accepted = true;
    }
    if (c.accepted) {
      loop_edges.emplace_back(best.key, q);
      loop_measurements.push_back(c.relative);
      ++result.accepted;
    }
    result.loops.push_back(c);
  }
  progress.finish();
  result.search_seconds = secondsSince(search_start);

  // The pose graph: a node per keyframe, the odometry between neighbours, the loops.
  const auto optimize_start = Clock::now();
  std::vector<Eigen::Vector3d> t(keys.size());
  std::vector<Eigen::Quaterniond> r(keys.size());
  for (std::size_t k = 0; k < keys.size(); ++k) {
    t[k] = poses[keys[k]].translation();
    r[k] = Eigen::Quaterniond(poses[keys[k]].linear()).normalized();
  }
  std::vector<Pose> optimized_keys(keys.size());
  for (std::size_t k = 0; k < keys.size(); ++k) optimized_keys[k] = poses[keys[k]];
  if (!loop_edges.empty()) {
    ceres::Problem problem;
    auto addEdge = [&](std::size_t a, std::size_t b, const Pose& measured, double sigma_m, double sigma_rad,
                       ceres::LossFunction* loss) {
      auto* cost =
          new ceres::AutoDiffCostFunction<EdgeError, 6, 3, 4, 3, 4>(new EdgeError(measured, sigma_m, sigma_rad));
      problem.AddResidualBlock(cost, loss, t[a].data(), r[a].coeffs().data(), t[b].data(), r[b].coeffs().data());
    };
    for (std::size_t k = 1; k < keys.size(); ++k) {
      const Pose measured = poses[keys[k - 1]].inverse() * poses[keys[k]];
      const double length = measured.translation().norm();
      addEdge(k - 1, k, measured, o.odometry_sigma_m + o.odometry_sigma_per_m * length,
              (o.odometry_sigma_deg + o.odometry_sigma_deg_per_m * length) * kRadiansPerDegree, nullptr);
    }
    for (std::size_t e = 0; e < loop_edges.size(); ++e)
      addEdge(loop_edges[e].first, loop_edges[e].second, loop_measurements[e], o.loop_sigma_m,
              o.loop_sigma_deg * kRadiansPerDegree, new ceres::CauchyLoss(1.0));
    for (std::size_t k = 0; k < keys.size(); ++k)
      problem.SetManifold(r[k].coeffs().data(), new ceres::EigenQuaternionManifold);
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
    for (std::size_t k = 0; k < keys.size(); ++k) optimized_keys[k] = makePose(t[k], r[k].normalized());
  }

  // Each frame takes the correction of its keyframes, blended between the two around it.
  result.poses.resize(poses.size());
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
    result.poses[f] = correction * poses[f];
  }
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

std::string SlamResult::loopsCsv() const {
  std::string csv =
      "query_frame,match_frame,travel_m,odometry_gap_m,descriptor_distance,inlier_ratio,constraint,"
      "runner_up_inlier_ratio,accepted,verdict,x,y,z,yaw_deg\n";
  for (const LoopCandidate& c : loops) {
    char line[320];
    const RollPitchYaw rpy = rpyFromRotation(c.relative.linear());
    std::snprintf(line, sizeof line, "%zu,%zu,%.2f,%.3f,%.4f,%.4f,%.4f,%.4f,%d,", c.query_frame, c.match_frame,
                  c.travel, c.odometry_gap, c.descriptor_distance, c.inlier_ratio, c.constraint,
                  c.runner_up_inlier_ratio, c.accepted ? 1 : 0);
    csv += line;
    csv += csvField(c.verdict);
    std::snprintf(line, sizeof line, ",%.4f,%.4f,%.4f,%.4f\n", c.relative.translation().x(),
                  c.relative.translation().y(), c.relative.translation().z(), rpy.yaw / kRadiansPerDegree);
    csv += line;
  }
  return csv;
}

}  // namespace lidarloc
