#pragma once
// Runs registration methods over a recording: one pass that reads each scan once and
// feeds it to every method, plausibility checks with a constant-velocity fallback,
// trajectories chained from the first ground-truth pose, and the per-method result
// folders of `lidarloc run` (RESULTS/<method>/, README "Registration methods").
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/recording/recording.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registration.h"

namespace lidarloc {

// What the runner accepts from a method (the "plausibility" section of the defaults).
struct PlausibilityLimits {
  double max_speed_mps = 0;
  double max_angular_speed_dps = 0;
  double min_inlier_ratio = 0;
  bool reject_unconverged = true;

  // From the merged "plausibility" parameters (see assets/config/registration.json).
  static PlausibilityLimits fromParameters(const nlohmann::json& params);
  nlohmann::json toJson() const;
};

// Why an estimate is rejected: "diverged" (non-finite), "unconverged", "fitness"
// (too few inliers) or "motion" (beyond the physical limits over dt seconds); empty
// when it is accepted. dt <= 0 (timestamps that do not increase) counts as 0.1 s.
std::string implausibility(const FrameRegistration& estimate, double dt, const PlausibilityLimits& limits);

struct FrameRecord {
  std::size_t index = 0;
  std::int64_t id = 0;
  double timestamp = 0;
  FrameRegistration registration;  // as estimated; time_ms covers estimate() + commit()
  Pose motion = Pose::Identity();  // committed: the estimate, or the prediction if flagged
  bool flagged = false;
  std::string reason;
};

struct RunTotals {
  std::size_t frames = 0;  // frames in the trajectory
  std::size_t pairs = 0;   // frames registered (all but the first): the timing sample
  double median_ms = 0;
  double mean_ms = 0;
  double hz = 0;             // 1000 / mean_ms
  std::size_t failures = 0;  // flagged frames
};

struct MethodRun {
  std::string method;
  nlohmann::json parameters;
  std::size_t every = 1;  // every N-th frame of the recording was registered
  std::vector<FrameRecord> frames;
  std::vector<Pose> poses;  // sensor pose per frame, recording's world frame
  // A method's own tables, written into its folder beside the others (name, contents):
  // slam's loops.csv.
  std::vector<std::pair<std::string, std::string>> extra_files;
  RunTotals totals() const;
};

struct RegistrationTask {
  std::unique_ptr<Registration> method;
  std::size_t max_frames = 0;  // frames to register; 0: as many as the pass runs
};

// The methods a --method value names: "all" (every method, in registry order) or
// names separated by commas. Unknown or repeated names throw Error.
std::vector<std::string> parseMethodList(const std::string& list);

// The section of the parameter files that configures `lidarloc localize`.
inline constexpr const char* kLocalizeSection = "localize";

// The methods, created with the user's overrides, and the runner's limits. Every
// overridden section must be a method or "plausibility"; errors name the origin.
struct RegistrationSetup {
  std::vector<RegistrationTask> tasks;
  PlausibilityLimits limits;
};
RegistrationSetup setUpRegistration(const std::vector<std::string>& methods, const ParameterOverrides& overrides);

struct PassOptions {
  PlausibilityLimits limits;
  std::size_t max_frames = 0;  // frames to register; 0: the whole recording
  // Registers frames 0, N, 2N, ... of the recording (sparse keyframes from any
  // recording); their motions and plausibility span N frames' time.
  std::size_t every = 1;
  // Scans read on a thread of their own, ahead of registration; off, each scan is read
  // between registrations (bench compares the two).
  bool read_ahead = true;
};

// Registers the recording with every task in one pass. Throws Error when interrupted
// (lidarloc::interruptRequested()) and InputError on an unreadable scan; writes nothing.
std::vector<MethodRun> registerRecording(const Recording& recording, std::vector<RegistrationTask>& tasks,
                                         const PassOptions& options);

// The result folders of one run. Created (as staging folders) before the pass, so
// that an unwritable RESULTS fails at once; filled and renamed into place by
// writeAndCommit(). Destroyed before that (failure, Ctrl-C), it leaves nothing behind.
class ResultFolders {
 public:
  // RESULTS may exist and hold other things; each RESULTS/<method>/ is replaced only
  // as the policy allows (see atomic_output.h).
  ResultFolders(const std::filesystem::path& results, const std::vector<std::string>& methods,
                const OutputPolicy& policy);
  // Writes poses_kitti.txt, poses_tum.txt, pairs/, frames.csv and run.json for every
  // run, then renames all folders into place.
  void writeAndCommit(const Recording& recording, const std::vector<MethodRun>& runs, const PlausibilityLimits& limits);

 private:
  std::vector<std::string> methods_;
  OutputContainer results_;
  std::vector<std::unique_ptr<AtomicDirectory>> folders_;
};

}  // namespace lidarloc
