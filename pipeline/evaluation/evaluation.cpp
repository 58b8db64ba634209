#include "pipeline/evaluation/evaluation.h"

#include <cmath>
#include <cstdio>
#include <set>

namespace lidarloc::evaluation {
namespace fs = std::filesystem;
namespace {

// Up to 8 round lengths (1, 2 or 5 x 10^k m) that fit a path, for the hint when the
// default KITTI lengths do not.
std::string suggestedSegments(double path_length) {
  if (!(path_length > 0)) return "";
  const double rough = path_length / 5.0;
  const double decade = std::pow(10.0, std::floor(std::log10(rough)));
  double step = decade;
  for (double factor : {2.0, 5.0})
    if (factor * decade <= rough) step = factor * decade;
  std::string lengths;
  for (int k = 1; k <= 8 && k * step < path_length; ++k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", k * step);
    lengths += (lengths.empty() ? "" : ",") + std::string(buf);
  }
  return lengths.empty() ? "" : "; shorter lengths fit, e.g. --segments " + lengths;
}

}  // namespace

MethodEvaluation evaluateMethod(const MethodEstimate& estimate, const GroundTruth& ground_truth,
                                const EvaluationOptions& options) {
  MethodEvaluation m;
  m.method = estimate.trajectory.name;
  m.estimate = estimate.trajectory;
  m.run = estimate.run;
  m.association = associate(estimate.trajectory, ground_truth.trajectory, options.association);
  m.matched = matchedPoses(estimate.trajectory, ground_truth.trajectory, m.association);
  m.alignment = computeAlignment(m.matched.ground_truth, m.matched.estimate, options.alignment);
  m.aligned_estimate = m.alignment.apply(m.matched.estimate);
  m.thesis = computeThesisMetrics(m.matched.ground_truth, m.aligned_estimate);
  m.ate = computeAte(m.matched.ground_truth, m.aligned_estimate);
  m.rpe = computeRpe(m.matched.ground_truth, m.aligned_estimate, options.rpe);
  m.drift = computeKittiDrift(m.matched.ground_truth_as_written, m.matched.estimate_as_written, options.drift);

  const Association& a = m.association;
  if (a.size() < a.estimate_poses)
    m.warnings.push_back(std::to_string(a.estimate_poses - a.size()) + " of " + std::to_string(a.estimate_poses) +
                         " estimated poses have no ground-truth match and are not evaluated");
  if (a.size() < a.ground_truth_poses)
    m.warnings.push_back(std::to_string(a.ground_truth_poses - a.size()) + " of " +
                         std::to_string(a.ground_truth_poses) + " ground-truth poses have no estimate");
  for (const std::string& w : m.alignment.warnings) m.warnings.push_back(w);
  if (m.run && m.run->hasFailures())
    m.warnings.push_back(
        "the run reports failed or flagged frames (frames.csv flagged: " + std::to_string(m.run->flagged) +
        ", run.json failures: " + (m.run->failures ? std::to_string(*m.run->failures) : std::string("n/a")) + ")");
  if (!m.rpe.available()) m.warnings.push_back("RPE not available: " + m.rpe.unavailable);
  if (!m.drift.available())
    m.warnings.push_back("KITTI drift not available: " + m.drift.unavailable + suggestedSegments(m.drift.path_length));
  return m;
}

Evaluation evaluate(const std::vector<fs::path>& results, const fs::path& ground_truth,
                    const EvaluationOptions& options) {
  return evaluate(results, loadGroundTruth(ground_truth, options.recording), options);
}

Evaluation evaluate(const std::vector<fs::path>& results, GroundTruth ground_truth, const EvaluationOptions& options) {
  Evaluation e;
  e.ground_truth = std::move(ground_truth);
  e.options = options;
  std::set<std::string> names;
  for (const fs::path& path : results) {
    for (const MethodEstimate& estimate : loadEstimates(path, e.ground_truth)) {
      MethodEvaluation m = evaluateMethod(estimate, e.ground_truth, options);
      std::string unique = m.method;
      for (int k = 2; names.count(unique); ++k) unique = m.method + "-" + std::to_string(k);
      m.method = unique;
      names.insert(unique);
      e.methods.push_back(std::move(m));
    }
  }
  return e;
}

}  // namespace lidarloc::evaluation
