#pragma once
// Pairing estimated poses with ground-truth poses: by frame id, by timestamp within a
// tolerance, or by position in the sequence (KITTI files have neither ids nor times).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/evaluation/trajectory.h"

namespace lidarloc::evaluation {

enum class AssociationMode { Auto, FrameId, Timestamp, Index };
const char* associationModeName(AssociationMode mode);
// "auto", "id", "time", "index"; throws Error on anything else.
AssociationMode parseAssociationMode(const std::string& name);

struct AssociationOptions {
  // Auto: frame id when both sides have ids, else timestamp when both have times,
  // else index (which needs one estimate per ground-truth pose).
  AssociationMode mode = AssociationMode::Auto;
  double max_time_difference = 0.01;  // seconds, for Timestamp
  std::size_t min_matches = 2;        // fewer is an error
};

struct Association {
  AssociationMode mode = AssociationMode::Index;  // the mode used (never Auto)
  // Matched index pairs, in increasing ground-truth order.
  std::vector<std::size_t> estimate_index;
  std::vector<std::size_t> ground_truth_index;
  std::size_t estimate_poses = 0;
  std::size_t ground_truth_poses = 0;
  double largest_time_difference = 0;  // seconds, Timestamp mode
  std::size_t size() const { return estimate_index.size(); }
};

// Throws Error, naming both sources and what did not match, when fewer than
// options.min_matches poses pair up or the keys the mode needs are missing.
Association associate(const Trajectory& estimate, const Trajectory& ground_truth, const AssociationOptions& options);

// The associated poses side by side, in ground-truth order: what every metric works on.
struct MatchedPoses {
  std::vector<Pose> ground_truth;
  std::vector<Pose> estimate;
  // The same poses as their sources wrote them (Trajectory::matrixAsWritten).
  std::vector<Eigen::Matrix4d> ground_truth_as_written;
  std::vector<Eigen::Matrix4d> estimate_as_written;
  std::vector<std::int64_t> ids;   // the ground truth's ids, else the estimate's, else the GT index
  std::vector<double> timestamps;  // the ground truth's, else the estimate's; empty when neither has times
  std::size_t size() const { return ground_truth.size(); }
};
MatchedPoses matchedPoses(const Trajectory& estimate, const Trajectory& ground_truth, const Association& association);

}  // namespace lidarloc::evaluation
