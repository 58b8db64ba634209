#include "pipeline/registration/odometry/lidarloc_odometry.h"

#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/registration/odometry/downsampling.h"
#include "pipeline/registration/odometry/local_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/registration/odometry/scan_to_map.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc {
namespace {

using odometry::Vector6d;

// Robust kernel scales of the two alignment stages: per unit of the adaptive sigma
// for the first (KISS-ICP uses sigma / 3; a wider kernel lets a scan that starts at
// speed, without a motion model yet, be pulled in from farther away), per metre of
// map voxel for the refining second.
constexpr double kCoarseKernelPerSigma = 2.0 / 3.0;
constexpr double kFineKernelPerVoxel = 0.1;
// Recovery: the wide basin's scale per unit of the adaptive one, and the turns about
// the vertical axis tried from the prediction, nearest first (degrees).
constexpr double kWideBasin = 3.0;
// A derived voxel (voxel_size 0) starts at max_range / 100 and is halved until the
// first scan keeps this many registration points, but not below kMinDerivedVoxel: a
// corridor or a handheld scan of a room constrains six degrees of freedom at its own
// scale, a street keeps max_range / 100.
constexpr std::size_t kMinRegistrationPoints = 1000;
constexpr double kMinDerivedVoxel = 0.05;
constexpr double kRecoveryYawsDeg[] = {30, -30, 60, -60, 90, -90, 135, -135, 180};

// ---------------------------------------------------------------- parameters
template <typename T>
using Field = T LidarlocOdometryParams::*;

struct ParamFields {
  std::vector<std::pair<const char*, Field<double>>> numbers;
  std::vector<std::pair<const char*, Field<int>>> integers;
  std::vector<std::pair<const char*, Field<bool>>> flags;
};

const ParamFields& paramFields() {
  static const ParamFields fields{{{"max_range", &LidarlocOdometryParams::max_range},
                                   {"min_range", &LidarlocOdometryParams::min_range},
                                   {"voxel_size", &LidarlocOdometryParams::voxel_size},
                                   {"initial_threshold", &LidarlocOdometryParams::initial_threshold},
                                   {"min_motion", &LidarlocOdometryParams::min_motion},
                                   {"convergence", &LidarlocOdometryParams::convergence},
                                   {"recovery_inlier_ratio", &LidarlocOdometryParams::recovery_inlier_ratio}},
                                  {{"max_points_per_voxel", &LidarlocOdometryParams::max_points_per_voxel},
                                   {"max_iterations", &LidarlocOdometryParams::max_iterations},
                                   {"threads", &LidarlocOdometryParams::threads}},
                                  {{"point_to_plane", &LidarlocOdometryParams::point_to_plane},
                                   {"deskew", &LidarlocOdometryParams::deskew},
                                   {"time_scaled_prediction", &LidarlocOdometryParams::time_scaled_prediction},
                                   {"recovery", &LidarlocOdometryParams::recovery}}};
  return fields;
}

[[noreturn]] void badParameter(const std::string& key, const std::string& what) {
  throw Error("lidarloc odometry parameter '" + key + "': " + what);
}

void validate(const LidarlocOdometryParams& p) {
  if (!(p.max_range > 0)) badParameter("max_range", "must be positive");
  if (!(p.min_range >= 0 && p.min_range < p.max_range)) badParameter("min_range", "must lie in [0, max_range)");
  if (!(p.voxel_size >= 0)) badParameter("voxel_size", "must be positive (or 0 for max_range / 100)");
  if (p.max_points_per_voxel < 1 || p.max_points_per_voxel > 255)
    badParameter("max_points_per_voxel", "must lie in [1, 255]");
  if (!(p.initial_threshold > 0)) badParameter("initial_threshold", "must be positive");
  if (!(p.min_motion >= 0)) badParameter("min_motion", "must not be negative");
  if (p.max_iterations < 1) badParameter("max_iterations", "must be at least 1");
  if (!(p.convergence > 0)) badParameter("convergence", "must be positive");
  if (p.threads < 0) badParameter("threads", "must not be negative (0 = all cores)");
  if (!(p.recovery_inlier_ratio >= 0 && p.recovery_inlier_ratio <= 1))
    badParameter("recovery_inlier_ratio", "must lie in [0, 1]");
}

// ---------------------------------------------------------------- adaptive threshold
// The correspondence scale sigma is the RMS of the observed prediction errors, each
// measured as the displacement it causes at max_range (translation plus the arc of the
// rotation), so that it bounds how far a correct correspondence can be off.
class AdaptiveThreshold {
 public:
  AdaptiveThreshold(double initial, double min_motion, double max_range)
      : initial_(initial), min_motion_(min_motion), max_range_(max_range) {}

  double sigma() const { return samples_ ? std::sqrt(sum_squares_ / samples_) : initial_; }

  void addDeviation(const Pose& deviation) {
    const double angle = rotationAngle(deviation.linear());
    const double error = deviation.translation().norm() + 2.0 * max_range_ * std::sin(angle / 2.0);
    if (error > min_motion_) {
      sum_squares_ += error * error;
      ++samples_;
    }
  }

 private:
  double initial_, min_motion_, max_range_;
  double sum_squares_ = 0;
  std::size_t samples_ = 0;
};

// ---------------------------------------------------------------- odometry
class LidarlocOdometry final : public Registration {
 public:
  explicit LidarlocOdometry(const LidarlocOdometryParams& params)
      : params_(params),
        arena_(params.threads > 0 ? params.threads : tbb::task_arena::automatic),
        voxel_(params.effectiveVoxelSize()),
        map_(static_cast<float>(voxel_), params.max_points_per_voxel),
        bootstrap_map_(map_),
        threshold_(params.initial_threshold, params.min_motion, params.max_range) {
    downsampling_ = downsamplingFor(voxel_);
  }

  ~LidarlocOdometry() noexcept override {
    // An error of the last map update has no estimate() left to report it.
    try {
      arena_.execute([&] { map_update_.wait(); });
    } catch (...) {
    }
  }

  std::string name() const override { return "lidarloc"; }
  nlohmann::json parameters() const override {
    nlohmann::json j = params_.toJson();
    j["voxel_size"] = voxel_;  // as derived from the first scan, when it was derived
    return j;
  }

  FrameRegistration estimate(const PointCloud& scan, double timestamp) override {
    const auto start = std::chrono::steady_clock::now();
    checkInput(scan, timestamp);
    pending_.valid = false;
    pending_.timestamp = timestamp;

    FrameRegistration out;
    arena_.execute([&] {
      pending_.voxel = voxel_;
      downsampler_.downsample(scan, downsampling_, pending_.scan);
      if (!has_previous_ && params_.voxel_size <= 0)
        while (pending_.scan.coarse.size() < kMinRegistrationPoints && pending_.voxel / 2 >= kMinDerivedVoxel) {
          pending_.voxel /= 2;
          downsampler_.downsample(scan, downsamplingFor(pending_.voxel), pending_.scan);
        }
      map_update_.wait();
      if (pending_.scan.coarse.empty())
        throw Error("lidarloc odometry: none of the scan's " + std::to_string(scan.size()) +
                    " points lies within the range limits [" + std::to_string(params_.min_range) + ", " +
                    std::to_string(params_.max_range) + "] m (timestamp " + std::to_string(timestamp) + ")");
      out.points_in = scan.size();
      out.points_used = pending_.scan.coarse.size();
      if (!has_previous_) {
        // The first scan defines the map frame: nothing to align it to.
        pending_.prediction = Pose::Identity();
        out.motion = Pose::Identity();
        out.converged = true;
        out.inlier_ratio = 1;
        return;
      }
      const double dt = timestamp - last_timestamp_;
      pending_.prediction = predictMotion(dt);
      const bool deskew = scan.hasTime() && params_.deskew;
      // While the map holds only the raw first scan, align raw to raw first.
      const bool raw_map = first_scan_.has_value();
      odometry::AlignmentResult aligned = align(map_, pending_.prediction, velocity_, deskew && !raw_map, dt);
      if (raw_map && deskew && dt > 0) aligned = bootstrapDeskewed(aligned, dt);
      out.start = "prediction";
      if (params_.recovery && !succeeded(aligned)) aligned = recover(aligned, deskew && !raw_map, dt, out.start);
      out.motion = aligned.motion;
      out.iterations = aligned.iterations;
      out.converged = aligned.converged;
      out.fitness = aligned.mean_squared_distance;
      out.inlier_ratio = static_cast<double>(aligned.correspondences) / static_cast<double>(out.points_used);
    });
    pending_.valid = true;
    out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

  void commit(const Pose& motion) override {
    if (!pending_.valid) throw Error("lidarloc odometry: commit() called without a preceding estimate()");
    if (!motion.matrix().allFinite()) throw Error("lidarloc odometry: commit() given a non-finite motion");
    const double dt = has_previous_ ? pending_.timestamp - last_timestamp_ : 0.0;
    if (!has_previous_ && pending_.voxel != voxel_) {
      // The first scan chose the scale (the map is still empty).
      voxel_ = pending_.voxel;
      downsampling_ = downsamplingFor(voxel_);
      map_ = odometry::LocalMap(static_cast<float>(voxel_), params_.max_points_per_voxel);
      bootstrap_map_ = map_;
    }
    if (has_previous_) {
      threshold_.addDeviation(pending_.prediction.inverse() * motion);
      last_motion_ = motion;
      if (dt > 0) velocity_ = odometry::se3Log(motion) / dt;
    }
    pose_ = pose_ * motion;
    // Rounding would otherwise accumulate in the rotation over long drives.
    pose_.linear() = Eigen::Quaterniond(pose_.linear()).normalized().toRotationMatrix();

    // The map update runs on the arena's other cores while the next estimate()
    // downsamples its scan (each of them mostly on one core), and that estimate()
    // waits for it before aligning. With one thread it runs when that estimate() waits.
    std::swap(committed_scan_, pending_.scan);
    const bool keep_first_scan = !has_previous_ && !committed_scan_.fine_time.empty() && params_.deskew;
    arena_.execute([&] {
      map_update_.run(
          [this, pose = pose_, velocity = velocity_, keep_first_scan] { updateMap(pose, velocity, keep_first_scan); });
    });
    last_timestamp_ = pending_.timestamp;
    has_previous_ = true;
    pending_.valid = false;
  }

 private:
  // The map stores points at half the voxel, registration uses 3/2 of it.
  odometry::ScanDownsampler::Settings downsamplingFor(double voxel) const {
    const auto v = static_cast<float>(voxel);
    return {static_cast<float>(params_.min_range), static_cast<float>(params_.max_range), 0.5f * v, 1.5f * v};
  }

  void checkInput(const PointCloud& scan, double timestamp) const {
    if (scan.empty())
      throw Error("lidarloc odometry: empty scan (no points) at timestamp " + std::to_string(timestamp));
    if (scan.hasTime() && scan.time.size() != scan.points.size())
      throw Error("lidarloc odometry: scan has " + std::to_string(scan.points.size()) + " points but " +
                  std::to_string(scan.time.size()) + " point times");
    if (!std::isfinite(timestamp)) throw Error("lidarloc odometry: non-finite frame timestamp");
    if (has_previous_ && timestamp < last_timestamp_)
      throw Error("lidarloc odometry: timestamp " + std::to_string(timestamp) + " goes back from " +
                  std::to_string(last_timestamp_));
  }

  // Constant velocity: the last motion, scaled to this frame's interval where the
  // intervals are known (dropped frames, keyframes), else repeated.
  Pose predictMotion(double dt) const {
    if (params_.time_scaled_prediction && velocity_ && dt > 0) return odometry::se3Exp(*velocity_ * dt);
    return last_motion_;
  }

  double inlierRatio(const odometry::AlignmentResult& aligned) const {
    return static_cast<double>(aligned.correspondences) / static_cast<double>(pending_.scan.coarse.size());
  }
  bool succeeded(const odometry::AlignmentResult& aligned) const {
    return aligned.converged && inlierRatio(aligned) >= params_.recovery_inlier_ratio;
  }

  // The alignment from the prediction failed: the other starts in order (see the
  // "recovery" parameter), and the first that succeeds; if none does, the one with the
  // most points on the map, the failed one included. (Measured on the 1 Hz drives of
  // bench_keyframes, this beat keeping the failed one, and keeping the best of the starts
  // within 30 degrees of the prediction.)
  odometry::AlignmentResult recover(odometry::AlignmentResult best, bool deskew, double dt, std::string& start) {
    const int failed_iterations = best.iterations;
    auto attempt = [&](const Pose& from, double basin, const std::string& name) {
      odometry::AlignmentResult found = align(map_, from, velocity_, deskew, dt, basin);
      found.iterations += failed_iterations;
      const bool success = succeeded(found);
      if (success || (found.converged && (!best.converged || inlierRatio(found) > inlierRatio(best)))) {
        best = found;
        start = name;
      }
      return success;
    };
    if (attempt(Pose::Identity(), 1, "zero motion") || attempt(pending_.prediction, kWideBasin, "wide basin"))
      return best;
    for (const double yaw : kRecoveryYawsDeg) {
      Pose turned = pending_.prediction;
      turned.linear() = turned.linear() * Eigen::AngleAxisd(yaw * kRadiansPerDegree, Eigen::Vector3d::UnitZ()).matrix();
      char name[16];
      std::snprintf(name, sizeof name, "yaw %+.0f", yaw);
      if (attempt(turned, kWideBasin, name)) return best;
    }
    return best;
  }

  // Aligns the pending scan's registration points to a map, starting from a predicted
  // motion, in two stages. The first, at the adaptive scale (3 sigma correspondences,
  // 2/3 sigma kernel), pulls the scan in. The second caps the scale at the map
  // resolution (one voxel, voxel / 10 kernel), which weighs down the imperfect
  // correspondences the wide kernel still lets in. Timed scans are deskewed with
  // `velocity` (when known) for the first stage and with the velocity of the first
  // stage's motion for the second. basin widens the first stage (recovery's wide basin).
  odometry::AlignmentResult align(const odometry::LocalMap& map, const Pose& predicted,
                                  const std::optional<Vector6d>& velocity, bool deskew, double dt, double basin = 1) {
    const std::vector<Eigen::Vector3f>& points = pending_.scan.coarse;
    const std::vector<float>& times = pending_.scan.coarse_time;
    const std::vector<Eigen::Vector3f>* source = &points;
    if (deskew && velocity) {
      deskewer_.deskew(points, times, *velocity, deskewed_);
      source = &deskewed_;
    }
    const double voxel = voxel_;
    const double sigma = basin == 1 ? threshold_.sigma() : std::max(basin * threshold_.sigma(), voxel);
    odometry::AlignmentSettings settings;
    settings.max_correspondence_distance = static_cast<float>(3.0 * sigma);
    settings.kernel_scale = kCoarseKernelPerSigma * sigma;
    settings.max_iterations = params_.max_iterations;
    settings.convergence_step = params_.convergence;
    settings.point_to_plane = params_.point_to_plane;
    const odometry::AlignmentResult coarse = odometry::alignToMap(*source, map, pose_, predicted, settings);
    const bool redeskew = deskew && dt > 0;
    const double fine_kernel = kFineKernelPerVoxel * voxel;
    if (!coarse.converged || (!redeskew && settings.kernel_scale <= fine_kernel)) return coarse;
    if (redeskew) {
      deskewer_.deskew(points, times, odometry::se3Log(coarse.motion) / dt, deskewed_);
      source = &deskewed_;
    }
    settings.max_correspondence_distance = static_cast<float>(std::min(3.0 * sigma, voxel));
    settings.kernel_scale = std::min(settings.kernel_scale, fine_kernel);
    odometry::AlignmentResult fine = odometry::alignToMap(*source, map, pose_, coarse.motion, settings);
    fine.iterations += coarse.iterations;
    return fine;
  }

  // The second timed scan meets a map made of the raw first scan, whose skew is not
  // known yet. Alternates between deskewing the first scan with the velocity of the
  // motion found so far and aligning to it again.
  odometry::AlignmentResult bootstrapDeskewed(odometry::AlignmentResult aligned, double dt) {
    constexpr int kRounds = 2;
    for (int round = 0; round < kRounds && aligned.converged; ++round) {
      const Vector6d velocity = odometry::se3Log(aligned.motion) / dt;
      bootstrap_map_.clear();
      addScan(bootstrap_map_, first_scan_->scan, first_scan_->pose, velocity);
      const int iterations = aligned.iterations;
      aligned = align(bootstrap_map_, aligned.motion, velocity, true, dt);
      aligned.iterations += iterations;
    }
    return aligned;
  }

  // Adds the committed scan to the map at its pose and crops the map around it.
  void updateMap(const Pose& pose, const std::optional<Vector6d>& velocity, bool keep_first_scan) {
    if (first_scan_) {
      // The map holds only the first scan, which entered it before any velocity was
      // known: put it in again, deskewed with the first velocity.
      if (velocity) {
        map_.clear();
        addScan(map_, first_scan_->scan, first_scan_->pose, velocity);
      }
      first_scan_.reset();
      bootstrap_map_.clear();
    }
    addScan(map_, committed_scan_, pose, velocity);
    map_.removeFarFrom(pose.translation().cast<float>(), static_cast<float>(params_.max_range));
    if (keep_first_scan) first_scan_ = FirstScan{committed_scan_, pose};
  }

  // Adds a scan's points to `map` in the map frame, deskewed with the velocity when it is
  // known and the scan is timed.
  void addScan(odometry::LocalMap& map, const odometry::DownsampledScan& scan, const Pose& pose,
               const std::optional<Vector6d>& velocity) {
    const std::vector<Eigen::Vector3f>* points = &scan.fine;
    if (!scan.fine_time.empty() && params_.deskew && velocity) {
      deskewer_.deskew(scan.fine, scan.fine_time, *velocity, deskewed_);
      points = &deskewed_;
    }
    const Eigen::Matrix3f rotation = pose.linear().cast<float>();
    const Eigen::Vector3f translation = pose.translation().cast<float>();
    world_points_.resize(points->size());
    for (std::size_t i = 0; i < points->size(); ++i) world_points_[i] = rotation * (*points)[i] + translation;
    map.add(world_points_);
  }

  LidarlocOdometryParams params_;
  tbb::task_arena arena_;
  double voxel_;  // the map voxel: given, or derived from the first scan
  odometry::ScanDownsampler::Settings downsampling_;
  odometry::ScanDownsampler downsampler_;
  odometry::SweepDeskewer deskewer_;
  odometry::LocalMap map_;
  odometry::LocalMap bootstrap_map_;  // scratch: the deskewed first scan
  AdaptiveThreshold threshold_;

  // State, changed only by commit().
  bool has_previous_ = false;
  double last_timestamp_ = 0;
  Pose pose_ = Pose::Identity();  // last committed sensor pose in the map frame
  Pose last_motion_ = Pose::Identity();
  std::optional<Vector6d> velocity_;  // body twist per second of the last motion, once known

  // The scan last passed to estimate(), kept for commit(), and scratch buffers.
  struct Pending {
    bool valid = false;
    double timestamp = 0;
    double voxel = 0;  // the voxel it was downsampled at
    Pose prediction = Pose::Identity();
    odometry::DownsampledScan scan;
  } pending_;
  // A timed first scan, kept until the first velocity allows deskewing it.
  struct FirstScan {
    odometry::DownsampledScan scan;
    Pose pose;
  };
  // Owned by the map update from commit() until the next estimate() has waited for it.
  odometry::DownsampledScan committed_scan_;
  std::optional<FirstScan> first_scan_;
  std::vector<Eigen::Vector3f> deskewed_;
  std::vector<Eigen::Vector3f> world_points_;
  tbb::task_group map_update_;  // last: waited for before the members it uses go
};

}  // namespace

LidarlocOdometryParams LidarlocOdometryParams::fromJson(const nlohmann::json& params) {
  // The given keys over the documented defaults (voxel_size 0 stays "derived"), read
  // with the checks every method's parameters go through.
  const nlohmann::json merged = ParameterDefaults::builtin().merged("lidarloc", params);
  const ParameterReader reader("lidarloc", merged);
  const ParamFields& fields = paramFields();
  LidarlocOdometryParams p;
  for (const auto& [name, field] : fields.numbers) p.*field = reader.number(name);
  for (const auto& [name, field] : fields.integers) p.*field = reader.integer(name);
  for (const auto& [name, field] : fields.flags) p.*field = reader.flag(name);
  validate(p);
  return p;
}

nlohmann::json LidarlocOdometryParams::toJson() const {
  nlohmann::json j = nlohmann::json::object();
  const ParamFields& fields = paramFields();
  for (const auto& [name, field] : fields.numbers) j[name] = this->*field;
  j["voxel_size"] = effectiveVoxelSize();
  for (const auto& [name, field] : fields.integers) j[name] = this->*field;
  for (const auto& [name, field] : fields.flags) j[name] = this->*field;
  return j;
}

std::unique_ptr<Registration> createLidarlocOdometry(const nlohmann::json& params) {
  return createLidarlocOdometry(LidarlocOdometryParams::fromJson(params));
}

std::unique_ptr<Registration> createLidarlocOdometry(const LidarlocOdometryParams& params) {
  validate(params);
  return std::make_unique<LidarlocOdometry>(params);
}

}  // namespace lidarloc
