#pragma once
// Trajectories to evaluate and the ground truth they are compared with, read from
// every source lidarloc knows:
//   - a `lidarloc run` output folder (one estimate per method subfolder), or one
//     method folder (poses_kitti.txt + frames.csv, poses_tum.txt, or pairs/);
//   - a KITTI 3x4 file (no frame ids, no times: associated by line index) or a TUM file;
//   - a folder of the thesis' per-pair results (AAAAAA-BBBBBB.txt), chained from the
//     ground-truth pose of the first source frame, as the thesis did.
// Ground truth is a recording (any layout Recording::open knows) or a trajectory file.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/recording.h"
#include "pipeline/recording/thesis_pairs.h"

namespace lidarloc::evaluation {

// A sequence of sensor poses (right-handed, world frame of the recording) with the
// keys it can be associated by. ids and timestamps are parallel to poses, or empty
// when the source has none.
struct Trajectory {
  std::string name;              // method name or file stem
  std::filesystem::path source;  // the file or folder it was read from
  std::string description;       // how it was read, for the report
  std::vector<Pose> poses;       // rigid: rotations exact (a KITTI file's made so by rigidPoseOf)
  // A KITTI file's own 3x4 values, parallel to poses; empty when the source has none
  // (TUM quaternions, pair chains, ground truth without a KITTI pose file).
  std::vector<Eigen::Matrix4d> as_written;
  std::vector<std::int64_t> ids;
  std::vector<double> timestamps;  // seconds

  std::size_t size() const { return poses.size(); }
  // Pose i as its source wrote it: what the KITTI drift reads.
  Eigen::Matrix4d matrixAsWritten(std::size_t i) const {
    return as_written.empty() ? poses[i].matrix() : as_written[i];
  }
  bool hasIds() const { return !ids.empty(); }
  bool hasTimestamps() const { return !timestamps.empty(); }
};

struct GroundTruth {
  Trajectory trajectory;
  bool from_recording = false;
  std::string layout;  // recording layout name, or "kitti-file" / "tum-file"
  // Recording::nativeFrameLeftHanded(): thesis-format pair results of this recording
  // are expressed in CARLA's left-handed sensor frame.
  bool native_frame_left_handed = false;
  std::vector<std::string> conventions;
};

// What `lidarloc run` recorded about a method besides its poses (run.json, frames.csv).
struct RunSummary {
  bool has_run_json = false;
  std::optional<double> hz;           // totals.hz
  std::optional<double> median_ms;    // totals.median_ms
  std::optional<double> mean_ms;      // totals.mean_ms
  std::optional<long long> failures;  // totals.failures
  // The prior map a `lidarloc localize` run tracked in (parameters.map.path).
  std::optional<std::filesystem::path> prior_map;
  bool has_frames_csv = false;
  std::size_t frames = 0;                           // rows of frames.csv
  std::size_t flagged = 0;                          // rows with flagged = 1
  std::size_t not_converged = 0;                    // rows with converged = 0
  std::map<std::string, std::size_t> flag_reasons;  // reason -> count, over flagged rows
  std::vector<std::int64_t> flagged_ids;
  // A `lidarloc slam` run's accepted loop closures (loops.csv): query and match frame ids.
  std::vector<std::pair<std::int64_t, std::int64_t>> loop_closures;

  // True when the run reports failed or flagged frames.
  bool hasFailures() const { return flagged > 0 || (failures && *failures > 0); }
};

struct MethodEstimate {
  Trajectory trajectory;
  std::optional<RunSummary> run;  // set for `lidarloc run` method folders
};

// A KITTI or TUM pose file, not a recording (a folder or a bag).
bool isTrajectoryFile(const std::filesystem::path& path);
// options choose a ROS bag's topics.
GroundTruth loadGroundTruth(const std::filesystem::path& recording_or_trajectory, const RecordingOptions& options = {});
// The ground truth of an open recording; InputError when a frame has none.
GroundTruth groundTruthOf(const Recording& recording);

// A KITTI or TUM file (detected from its first data line).
Trajectory loadTrajectoryFile(const std::filesystem::path& file);

// Every estimate found at path (see the header comment for what path may be). The
// ground truth anchors thesis-format pair chains. Throws InputError when nothing
// evaluable is there.
std::vector<MethodEstimate> loadEstimates(const std::filesystem::path& path, const GroundTruth& ground_truth);

// Reads frames.csv and run.json of a method folder (either may be absent).
RunSummary readRunSummary(const std::filesystem::path& method_folder);

// Chains thesis pair results into absolute poses. A pair's T maps source points into
// the target frame (p_B = T p_A), so T = inv(P_B) P_A and P_B = P_A * inv(T). The
// chain starts at the ground-truth pose of the first source frame; each following pair
// must start where the previous one ended (ids may skip frames: 000263-000265 is a
// valid link). When the ground truth's recording is left-handed (CARLA), T is first
// conjugated by S = diag(1, -1, 1) into lidarloc's right-handed frame. Timestamps are
// the ground truth's for the same frame ids.
//
// Checked against the thesis' own CARLA results (thesis-carla, 99 pairs): they carry no
// usable motion. Their translations are at most 4 mm a pair while the car moves up to
// 0.98 m, and their yaw is 1.04-2.16 deg a pair while the car drives straight
// (correlation with the ground-truth motion: yaw -0.003, forward 0.05). The data thus
// cannot tell P_A inv(T) from P_A T (every metric differs by under 2 %), so the
// composition follows the format's definition (PCL's final transformation maps the
// source A into the target B), the same as `lidarloc run` writes; pairs made from
// ground truth chain back onto it exactly (tests/test_evaluation.cpp).
Trajectory chainThesisPairs(const std::vector<ThesisPairResult>& pairs, const GroundTruth& ground_truth,
                            const std::string& name, const std::filesystem::path& source);

// Standard TUM ("timestamp tx ty tz qx qy qz qw") and KITTI (3x4 row-major) files that
// other evaluation tools read unchanged. TUM needs timestamps; KITTI holds the poses as
// their source wrote them (as_written) where it has them.
void writeTumTrajectory(const std::filesystem::path& file, const Trajectory& trajectory);
void writeKittiTrajectory(const std::filesystem::path& file, const Trajectory& trajectory);

}  // namespace lidarloc::evaluation
