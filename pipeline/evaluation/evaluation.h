#pragma once
// One call from result files to every metric: load the ground truth and the estimates,
// associate, align, compute. What `lidarloc eval`, the figures and the report use.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/evaluation/association.h"
#include "pipeline/evaluation/metrics.h"
#include "pipeline/evaluation/trajectory.h"

namespace lidarloc::evaluation {

struct EvaluationOptions {
  AssociationOptions association;
  // Applied before the thesis metrics, ATE and RPE. The KITTI drift always uses the
  // estimate as it is, as the devkit does (it is invariant to a rigid alignment).
  AlignmentMode alignment = AlignmentMode::Origin;
  RpeOptions rpe;
  DriftOptions drift;
  RecordingOptions recording;  // the ground truth's topics when it is a ROS bag
};

struct MethodEvaluation {
  std::string method;   // unique within an Evaluation
  Trajectory estimate;  // as loaded
  std::optional<RunSummary> run;
  Association association;
  MatchedPoses matched;  // ground truth and the unaligned estimate, in ground-truth order
  Alignment alignment;
  std::vector<Pose> aligned_estimate;  // parallel to matched
  ThesisMetrics thesis;                // aligned estimate
  AteResult ate;                       // aligned estimate
  RpeResult rpe;                       // aligned estimate (with the Sim3 scale when --align sim3)
  DriftResult drift;                   // unaligned estimate, as written (matched.*_as_written)
  std::vector<std::string> warnings;
};

MethodEvaluation evaluateMethod(const MethodEstimate& estimate, const GroundTruth& ground_truth,
                                const EvaluationOptions& options);

struct Evaluation {
  GroundTruth ground_truth;
  EvaluationOptions options;
  std::vector<MethodEvaluation> methods;  // in the order of the result paths
};

// Every estimate found at each path (see loadEstimates), against one ground truth.
// Method names are made unique ("icp", "icp-2") when several paths hold the same one.
Evaluation evaluate(const std::vector<std::filesystem::path>& results, const std::filesystem::path& ground_truth,
                    const EvaluationOptions& options);
// The same against ground truth already loaded.
Evaluation evaluate(const std::vector<std::filesystem::path>& results, GroundTruth ground_truth,
                    const EvaluationOptions& options);

}  // namespace lidarloc::evaluation
