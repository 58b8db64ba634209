#pragma once
// Trajectory error metrics on associated poses (ground truth[i] <-> estimate[i], in
// ground-truth order):
//   - the thesis' per-axis mean absolute and mean squared errors (its formulas 4.2-4.5);
//   - ATE after an alignment (none, first poses, SE3 or Sim3 Umeyama, like evo);
//   - RPE over a delta in frames or metres of ground-truth path;
//   - the KITTI odometry devkit's drift (evaluate_odometry.cpp, calcSequenceErrors).
// Units: metres and radians throughout; reports convert rotations to degrees.
// The thesis metrics, ATE and RPE read rigid poses (rotations exact); the drift reads
// the files' own matrices, as the devkit does.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"

namespace lidarloc::evaluation {

// Stated in every report: how angle differences are taken.
inline constexpr const char* kAngleWrapStatement =
    "angle differences (roll, pitch, yaw) are wrapped to (-pi, pi] before |.| or squaring";
inline constexpr const char* kEulerStatement =
    "roll, pitch, yaw of the sensor pose in the right-handed world frame, R = Rz(yaw) Ry(pitch) Rx(roll); for CARLA "
    "these are (roll, -pitch, -yaw) of CARLA's own angles, so absolute errors are the same in either convention";

struct Statistics {
  std::size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;  // std: population
};
// All zero with count 0 for no values.
Statistics statistics(const std::vector<double>& values);

// ---------------------------------------------------------------- thesis metrics
enum ThesisAxis { kAxisX, kAxisY, kAxisZ, kAxisRoll, kAxisPitch, kAxisYaw };
inline constexpr std::array<const char*, 6> kThesisAxisNames = {"x", "y", "z", "roll", "pitch", "yaw"};

struct ThesisMetrics {
  std::array<double, 6> mean_absolute{};  // AM: m (x, y, z), rad (roll, pitch, yaw)
  std::array<double, 6> mean_squared{};   // MSE: m^2, rad^2
  // Per pose: estimate - ground truth, angle differences wrapped to (-pi, pi].
  std::vector<std::array<double, 6>> errors;
};
ThesisMetrics computeThesisMetrics(const std::vector<Pose>& ground_truth, const std::vector<Pose>& estimate);

// ---------------------------------------------------------------- alignment
enum class AlignmentMode { None, Origin, SE3, Sim3 };
const char* alignmentModeName(AlignmentMode mode);
// "none", "origin", "se3", "sim3"; throws Error on anything else.
AlignmentMode parseAlignmentMode(const std::string& name);

// x -> scale * rotation * x + translation for positions; orientations are rotated only.
struct Alignment {
  AlignmentMode mode = AlignmentMode::None;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1;
  std::vector<std::string> warnings;  // e.g. collinear positions leave a rotation undetermined

  Pose apply(const Pose& estimate) const;
  std::vector<Pose> apply(const std::vector<Pose>& estimate) const;
};
// Origin: the first estimate pose is moved onto the first ground-truth pose.
// SE3 / Sim3: Umeyama's least-squares fit of the positions (Sim3 with scale); needs 3
// poses whose estimated positions are not all at one point, else throws Error.
Alignment computeAlignment(const std::vector<Pose>& ground_truth, const std::vector<Pose>& estimate,
                           AlignmentMode mode);

// ---------------------------------------------------------------- ATE
struct AteResult {
  Statistics translation;                                   // |t_gt - t_est| [m]
  Statistics rotation;                                      // angle(R_gt^T R_est) [rad]
  std::vector<double> translation_errors, rotation_errors;  // per pose
};
AteResult computeAte(const std::vector<Pose>& ground_truth, const std::vector<Pose>& aligned_estimate);

// ---------------------------------------------------------------- RPE
enum class DeltaUnit { Frames, Metres };
const char* deltaUnitName(DeltaUnit unit);  // "frames", "m"
DeltaUnit parseDeltaUnit(const std::string& name);

struct RpeOptions {
  double delta = 1;  // a whole number of frames, or metres
  DeltaUnit unit = DeltaUnit::Frames;
};
// Pairs (i, j): j = i + delta frames (counted in associated poses, like evo, so frames
// without an estimate are skipped over), or the first j whose ground-truth path from i is
// at least delta metres. Error E = inv(inv(G_i) G_j) * (inv(E_i) E_j); its translation
// norm and rotation angle (the same as for evo's inverse form).
struct RpeResult {
  RpeOptions options;
  Statistics translation;  // m
  Statistics rotation;     // rad
  std::vector<std::size_t> first, last;
  std::vector<double> translation_errors, rotation_errors;
  std::string unavailable;  // why there is no pair (empty when there are)
  bool available() const { return unavailable.empty(); }
};
RpeResult computeRpe(const std::vector<Pose>& ground_truth, const std::vector<Pose>& estimate,
                     const RpeOptions& options);

// ---------------------------------------------------------------- KITTI drift
std::vector<double> kittiSegmentLengths();  // 100, 200, ..., 800 m

struct DriftOptions {
  std::vector<double> lengths = kittiSegmentLengths();  // metres of ground-truth path
  std::size_t step = 10;                                // start frames: every step-th associated pose
};
struct DriftSegment {
  std::size_t first = 0, last = 0;  // pose indices
  double length = 0;                // the nominal segment length [m]
  double translation_error = 0;     // |t(E)| / length [fraction]
  double rotation_error = 0;        // angle(R(E)) / length [rad/m]
};
struct DriftLength {
  double length = 0;  // m
  std::size_t segments = 0;
  double translation_percent = 0;    // mean |t(E)| / length * 100
  double rotation_deg_per_100m = 0;  // mean angle / length, in deg per 100 m
};
struct DriftResult {
  DriftOptions options;
  double path_length = 0;  // ground truth, m
  std::vector<DriftSegment> segments;
  std::vector<DriftLength> per_length;  // lengths that had at least one segment: the lengths used
  // Means over all segments of all lengths, as the devkit's stats.txt (x100 and in deg/100 m).
  double translation_percent = 0;
  double rotation_deg_per_100m = 0;
  std::string unavailable;  // why there is no segment (empty when there are)
  bool available() const { return unavailable.empty(); }
};
// Exactly the devkit, on the poses as their files wrote them (MatchedPoses::*_as_written:
// a KITTI file's 3x4 values, rotations not corrected): cumulative ground-truth path d;
// starts at every step-th pose; for each length L the last pose is the first i >= start
// with d[i] > d[start] + L; E = inv(inv(P_est[a]) P_est[b]) * (inv(P_gt[a]) P_gt[b]) with
// general 4x4 inverses; rotation angle acos(clamp(0.5 (trace(R(E)) - 1), -1, 1)). In the
// devkit's precision: distances, per-segment errors and their sums in single precision
// (float), E in double. On short or accurate runs float's acos near 1 changes the
// rotation error by up to ~1 %, and so does a rotation 1e-5 from exact.
DriftResult computeKittiDrift(const std::vector<Eigen::Matrix4d>& ground_truth,
                              const std::vector<Eigen::Matrix4d>& estimate, const DriftOptions& options);

// Cumulative ground-truth path length at each pose (d[0] = 0).
std::vector<double> pathDistances(const std::vector<Pose>& poses);

}  // namespace lidarloc::evaluation
