#include "pipeline/evaluation/association.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <unordered_map>

#include "pipeline/common/error.h"

namespace lidarloc::evaluation {
namespace {

std::string describe(const Trajectory& t) { return t.source.string() + " (" + t.description + ")"; }

std::string timeRange(const Trajectory& t) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.3f..%.3f s", t.timestamps.front(), t.timestamps.back());
  return buf;
}

std::string idRange(const Trajectory& t) {
  const auto [lo, hi] = std::minmax_element(t.ids.begin(), t.ids.end());
  return std::to_string(*lo) + ".." + std::to_string(*hi);
}

void byFrameId(const Trajectory& est, const Trajectory& gt, Association& a) {
  std::unordered_map<std::int64_t, std::size_t> gt_index;
  for (std::size_t i = 0; i < gt.ids.size(); ++i)
    if (!gt_index.emplace(gt.ids[i], i).second)
      throw Error(describe(gt) + ": frame id " + std::to_string(gt.ids[i]) + " appears twice");
  std::unordered_map<std::int64_t, std::size_t> seen;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // (gt, est)
  for (std::size_t i = 0; i < est.ids.size(); ++i) {
    if (!seen.emplace(est.ids[i], i).second)
      throw Error(describe(est) + ": frame id " + std::to_string(est.ids[i]) + " appears twice");
    const auto it = gt_index.find(est.ids[i]);
    if (it != gt_index.end()) pairs.emplace_back(it->second, i);
  }
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [g, e] : pairs) {
    a.ground_truth_index.push_back(g);
    a.estimate_index.push_back(e);
  }
}

// Each estimate pose takes the nearest ground-truth time within the tolerance; a
// ground-truth pose is used at most once (the closer estimate keeps it).
void byTimestamp(const Trajectory& est, const Trajectory& gt, double max_diff, Association& a) {
  std::vector<std::size_t> gt_order(gt.size());
  std::iota(gt_order.begin(), gt_order.end(), 0);
  std::sort(gt_order.begin(), gt_order.end(),
            [&](std::size_t l, std::size_t r) { return gt.timestamps[l] < gt.timestamps[r]; });
  std::vector<long> best_estimate(gt.size(), -1);
  std::vector<double> best_diff(gt.size(), 0.0);
  for (std::size_t e = 0; e < est.size(); ++e) {
    const double t = est.timestamps[e];
    const auto it = std::lower_bound(gt_order.begin(), gt_order.end(), t,
                                     [&](std::size_t g, double value) { return gt.timestamps[g] < value; });
    long nearest = -1;
    double nearest_diff = max_diff;
    for (auto candidate : {it, it == gt_order.begin() ? gt_order.end() : it - 1}) {
      if (candidate == gt_order.end()) continue;
      const double diff = std::abs(gt.timestamps[*candidate] - t);
      if (diff <= nearest_diff) {
        nearest = static_cast<long>(*candidate);
        nearest_diff = diff;
      }
    }
    if (nearest < 0) continue;
    if (best_estimate[nearest] < 0 || nearest_diff < best_diff[nearest]) {
      best_estimate[nearest] = static_cast<long>(e);
      best_diff[nearest] = nearest_diff;
    }
  }
  for (std::size_t g = 0; g < gt.size(); ++g) {
    if (best_estimate[g] < 0) continue;
    a.ground_truth_index.push_back(g);
    a.estimate_index.push_back(static_cast<std::size_t>(best_estimate[g]));
    a.largest_time_difference = std::max(a.largest_time_difference, best_diff[g]);
  }
}

}  // namespace

const char* associationModeName(AssociationMode mode) {
  switch (mode) {
    case AssociationMode::Auto:
      return "auto";
    case AssociationMode::FrameId:
      return "id";
    case AssociationMode::Timestamp:
      return "time";
    case AssociationMode::Index:
      return "index";
  }
  return "?";
}

AssociationMode parseAssociationMode(const std::string& name) {
  for (AssociationMode m :
       {AssociationMode::Auto, AssociationMode::FrameId, AssociationMode::Timestamp, AssociationMode::Index})
    if (name == associationModeName(m)) return m;
  throw Error("unknown association '" + name + "': expected auto, id, time or index");
}

Association associate(const Trajectory& est, const Trajectory& gt, const AssociationOptions& options) {
  if (est.size() == 0) throw Error(describe(est) + ": no poses");
  if (gt.size() == 0) throw Error(describe(gt) + ": no poses");
  Association a;
  a.estimate_poses = est.size();
  a.ground_truth_poses = gt.size();
  a.mode = options.mode;
  if (a.mode == AssociationMode::Auto)
    a.mode = est.hasIds() && gt.hasIds()                 ? AssociationMode::FrameId
             : est.hasTimestamps() && gt.hasTimestamps() ? AssociationMode::Timestamp
                                                         : AssociationMode::Index;
  switch (a.mode) {
    case AssociationMode::FrameId:
      for (const Trajectory* t : {&est, &gt})
        if (!t->hasIds()) throw Error("cannot associate by frame id: " + describe(*t) + " has no frame ids");
      byFrameId(est, gt, a);
      break;
    case AssociationMode::Timestamp:
      for (const Trajectory* t : {&est, &gt})
        if (!t->hasTimestamps()) throw Error("cannot associate by timestamp: " + describe(*t) + " has no times");
      if (!(options.max_time_difference >= 0)) throw Error("--t-max-diff must be a time >= 0 s");
      byTimestamp(est, gt, options.max_time_difference, a);
      break;
    case AssociationMode::Index:
      if (est.size() != gt.size())
        throw Error("cannot associate by index: " + describe(est) + " has " + std::to_string(est.size()) +
                    " poses but the ground truth " + describe(gt) + " has " + std::to_string(gt.size()) +
                    "; without frame ids or times every ground-truth frame needs exactly one pose");
      for (std::size_t i = 0; i < est.size(); ++i) {
        a.estimate_index.push_back(i);
        a.ground_truth_index.push_back(i);
      }
      break;
    case AssociationMode::Auto:
      break;
  }
  const std::size_t needed = std::max<std::size_t>(options.min_matches, 1);
  if (a.size() < needed) {
    std::string detail;
    if (a.mode == AssociationMode::FrameId)
      detail = "estimate frame ids " + idRange(est) + ", ground truth " + idRange(gt);
    else if (a.mode == AssociationMode::Timestamp) {
      char tol[48];
      std::snprintf(tol, sizeof tol, "%g s", options.max_time_difference);
      detail =
          "estimate times " + timeRange(est) + ", ground truth " + timeRange(gt) + ", tolerance --t-max-diff " + tol;
    }
    throw Error("too few poses match: " + std::to_string(a.size()) + " of " + std::to_string(est.size()) +
                " estimated poses of " + describe(est) + " pair with the ground truth " + describe(gt) + " by " +
                associationModeName(a.mode) + " (at least " + std::to_string(needed) + " needed" +
                (detail.empty() ? "" : "; " + detail) + ")");
  }
  return a;
}

MatchedPoses matchedPoses(const Trajectory& est, const Trajectory& gt, const Association& a) {
  MatchedPoses m;
  const bool times = gt.hasTimestamps() || est.hasTimestamps();
  for (std::size_t k = 0; k < a.size(); ++k) {
    const std::size_t g = a.ground_truth_index[k], e = a.estimate_index[k];
    m.ground_truth.push_back(gt.poses[g]);
    m.estimate.push_back(est.poses[e]);
    m.ground_truth_as_written.push_back(gt.matrixAsWritten(g));
    m.estimate_as_written.push_back(est.matrixAsWritten(e));
    m.ids.push_back(gt.hasIds() ? gt.ids[g] : est.hasIds() ? est.ids[e] : static_cast<std::int64_t>(g));
    if (times) m.timestamps.push_back(gt.hasTimestamps() ? gt.timestamps[g] : est.timestamps[e]);
  }
  return m;
}

}  // namespace lidarloc::evaluation
