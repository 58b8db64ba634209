#include "pipeline/evaluation/metrics.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pipeline/common/error.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::evaluation {
namespace {

template <typename PoseType>
void checkSameSize(const std::vector<PoseType>& ground_truth, const std::vector<PoseType>& estimate, const char* what) {
  if (ground_truth.size() != estimate.size())
    throw Error(std::string(what) + ": " + std::to_string(ground_truth.size()) + " ground-truth poses but " +
                std::to_string(estimate.size()) + " estimated poses (associate them first)");
}

// The relative pose error of the devkit, E = inv(inv(E_a) E_b) * (inv(G_a) G_b), of rigid
// poses (RPE).
Pose relativeError(const Pose& gt_a, const Pose& gt_b, const Pose& est_a, const Pose& est_b) {
  return (est_a.inverse() * est_b).inverse() * (gt_a.inverse() * gt_b);
}
// The same of matrices as written, with the general inverse of the devkit's Matrix::inv.
Eigen::Matrix4d relativeErrorAsWritten(const Eigen::Matrix4d& gt_a, const Eigen::Matrix4d& gt_b,
                                       const Eigen::Matrix4d& est_a, const Eigen::Matrix4d& est_b) {
  return (est_a.inverse() * est_b).inverse() * (gt_a.inverse() * gt_b);
}

// Rotation angle in [0, pi] from the quaternion: exact near 0, where the trace formula
// acos((trace - 1) / 2) cannot resolve less than ~1e-8 rad. The drift keeps the trace
// formula, as the devkit.
double preciseRotationAngle(const Eigen::Matrix3d& r) {
  const Eigen::Quaterniond q(r);
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

std::string formatNumber(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Statistics statistics(const std::vector<double>& values) {
  Statistics s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0, sum_sq = 0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  const double n = static_cast<double>(values.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0;
  for (double v : values) var += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(var / n);
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  s.min = sorted.front();
  s.max = sorted.back();
  const std::size_t mid = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return s;
}

ThesisMetrics computeThesisMetrics(const std::vector<Pose>& ground_truth, const std::vector<Pose>& estimate) {
  checkSameSize(ground_truth, estimate, "thesis metrics");
  ThesisMetrics m;
  if (ground_truth.empty()) return m;
  for (std::size_t i = 0; i < ground_truth.size(); ++i) {
    const Eigen::Vector3d dt = estimate[i].translation() - ground_truth[i].translation();
    const RollPitchYaw g = rpyFromRotation(ground_truth[i].linear());
    const RollPitchYaw e = rpyFromRotation(estimate[i].linear());
    const std::array<double, 6> error = {
        dt.x(), dt.y(), dt.z(), wrapAngle(e.roll - g.roll), wrapAngle(e.pitch - g.pitch), wrapAngle(e.yaw - g.yaw)};
    for (int axis = 0; axis < 6; ++axis) {
      m.mean_absolute[axis] += std::abs(error[axis]);
      m.mean_squared[axis] += error[axis] * error[axis];
    }
    m.errors.push_back(error);
  }
  const double n = static_cast<double>(ground_truth.size());
  for (int axis = 0; axis < 6; ++axis) {
    m.mean_absolute[axis] /= n;
    m.mean_squared[axis] /= n;
  }
  return m;
}

const char* alignmentModeName(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::None:
      return "none";
    case AlignmentMode::Origin:
      return "origin";
    case AlignmentMode::SE3:
      return "se3";
    case AlignmentMode::Sim3:
      return "sim3";
  }
  return "?";
}

AlignmentMode parseAlignmentMode(const std::string& name) {
  for (AlignmentMode m : {AlignmentMode::None, AlignmentMode::Origin, AlignmentMode::SE3, AlignmentMode::Sim3})
    if (name == alignmentModeName(m)) return m;
  throw Error("unknown alignment '" + name + "': expected none, origin, se3 or sim3");
}

Pose Alignment::apply(const Pose& estimate) const {
  Pose aligned = Pose::Identity();
  aligned.linear() = rotation * estimate.linear();
  aligned.translation() = scale * (rotation * estimate.translation()) + translation;
  return aligned;
}

std::vector<Pose> Alignment::apply(const std::vector<Pose>& estimate) const {
  std::vector<Pose> aligned;
  aligned.reserve(estimate.size());
  for (const Pose& p : estimate) aligned.push_back(apply(p));
  return aligned;
}

Alignment computeAlignment(const std::vector<Pose>& ground_truth, const std::vector<Pose>& estimate,
                           AlignmentMode mode) {
  checkSameSize(ground_truth, estimate, "alignment");
  Alignment a;
  a.mode = mode;
  if (mode == AlignmentMode::None) return a;
  if (ground_truth.empty()) throw Error("alignment: no poses");
  if (mode == AlignmentMode::Origin) {
    const Pose t = ground_truth.front() * estimate.front().inverse();
    a.rotation = t.linear();
    a.translation = t.translation();
    return a;
  }
  const std::size_t n = ground_truth.size();
  if (n < 3)
    throw Error(std::string(alignmentModeName(mode)) + " alignment needs at least 3 associated poses, got " +
                std::to_string(n));
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (std::size_t i = 0; i < n; ++i) {
    src.col(i) = estimate[i].translation();
    dst.col(i) = ground_truth[i].translation();
  }
  // The spread of the positions decides whether the fit is determined at all.
  auto spread = [](const Eigen::Matrix3Xd& points) {
    const Eigen::Matrix3Xd centred = points.colwise() - points.rowwise().mean();
    return Eigen::JacobiSVD<Eigen::Matrix3d>(centred * centred.transpose() / points.cols()).singularValues();
  };
  const Eigen::Vector3d est_spread = spread(src), gt_spread = spread(dst);
  if (std::sqrt(est_spread(0)) < 1e-9)
    throw Error(std::string(alignmentModeName(mode)) +
                " alignment is undetermined: all estimated positions are at one point");
  for (const auto& [s, who] : {std::make_pair(est_spread, "estimated"), std::make_pair(gt_spread, "ground-truth")})
    if (s(1) < 1e-8 * s(0))
      a.warnings.push_back(std::string(who) + " positions are collinear: the " + alignmentModeName(mode) +
                           " rotation about the trajectory's direction is not determined");
  if (std::sqrt(est_spread(0)) < 0.01 * std::sqrt(gt_spread(0)))
    a.warnings.push_back("the estimated positions span under 1 % of the ground truth's: the " +
                         std::string(alignmentModeName(mode)) + " fit is poorly determined");
  const Eigen::Matrix4d t = Eigen::umeyama(src, dst, mode == AlignmentMode::Sim3);
  const Eigen::Matrix3d scaled = t.topLeftCorner<3, 3>();
  a.scale = mode == AlignmentMode::Sim3 ? std::cbrt(scaled.determinant()) : 1.0;
  a.rotation = nearestRotation(scaled / a.scale);
  a.translation = t.topRightCorner<3, 1>();
  if (mode == AlignmentMode::Sim3 && (a.scale < 0.5 || a.scale > 2.0))
    a.warnings.push_back("sim3 scale " + formatNumber(a.scale) + " is far from 1: the estimate's scale is off");
  return a;
}

AteResult computeAte(const std::vector<Pose>& ground_truth, const std::vector<Pose>& aligned_estimate) {
  checkSameSize(ground_truth, aligned_estimate, "ATE");
  AteResult r;
  for (std::size_t i = 0; i < ground_truth.size(); ++i) {
    r.translation_errors.push_back((ground_truth[i].translation() - aligned_estimate[i].translation()).norm());
    r.rotation_errors.push_back(
        preciseRotationAngle(ground_truth[i].linear().transpose() * aligned_estimate[i].linear()));
  }
  r.translation = statistics(r.translation_errors);
  r.rotation = statistics(r.rotation_errors);
  return r;
}

const char* deltaUnitName(DeltaUnit unit) { return unit == DeltaUnit::Frames ? "frames" : "m"; }

DeltaUnit parseDeltaUnit(const std::string& name) {
  if (name == "frames") return DeltaUnit::Frames;
  if (name == "m") return DeltaUnit::Metres;
  throw Error("unknown delta unit '" + name + "': expected frames or m");
}

std::vector<double> pathDistances(const std::vector<Pose>& poses) {
  std::vector<double> d(poses.size(), 0.0);
  for (std::size_t i = 1; i < poses.size(); ++i)
    d[i] = d[i - 1] + (poses[i].translation() - poses[i - 1].translation()).norm();
  return d;
}

RpeResult computeRpe(const std::vector<Pose>& ground_truth, const std::vector<Pose>& estimate,
                     const RpeOptions& options) {
  checkSameSize(ground_truth, estimate, "RPE");
  RpeResult r;
  r.options = options;
  const std::size_t n = ground_truth.size();
  if (options.unit == DeltaUnit::Frames) {
    if (!(options.delta >= 1) || options.delta != std::floor(options.delta))
      throw Error("RPE delta in frames must be a whole number >= 1, got " + formatNumber(options.delta));
    const auto step = static_cast<std::size_t>(options.delta);
    for (std::size_t i = 0; i + step < n; ++i) {
      r.first.push_back(i);
      r.last.push_back(i + step);
    }
  } else {
    if (!(options.delta > 0)) throw Error("RPE delta in metres must be > 0, got " + formatNumber(options.delta));
    const std::vector<double> d = pathDistances(ground_truth);
    for (std::size_t i = 0; i < n; ++i) {
      const auto it = std::lower_bound(d.begin() + i, d.end(), d[i] + options.delta);
      if (it == d.end()) break;
      r.first.push_back(i);
      r.last.push_back(static_cast<std::size_t>(it - d.begin()));
    }
  }
  if (r.first.empty()) {
    r.unavailable = "no pose pair " + formatNumber(options.delta) + " " + deltaUnitName(options.unit) +
                    " apart among " + std::to_string(n) + " poses";
    return r;
  }
  for (std::size_t k = 0; k < r.first.size(); ++k) {
    const std::size_t i = r.first[k], j = r.last[k];
    const Pose e = relativeError(ground_truth[i], ground_truth[j], estimate[i], estimate[j]);
    r.translation_errors.push_back(e.translation().norm());
    r.rotation_errors.push_back(preciseRotationAngle(e.linear()));
  }
  r.translation = statistics(r.translation_errors);
  r.rotation = statistics(r.rotation_errors);
  return r;
}

std::vector<double> kittiSegmentLengths() { return {100, 200, 300, 400, 500, 600, 700, 800}; }

namespace {
// The devkit's trajectoryDistances: float steps (differences of the double poses
// rounded to float) accumulated in float.
std::vector<float> devkitDistances(const std::vector<Eigen::Matrix4d>& poses) {
  std::vector<float> d(poses.size(), 0.0f);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const Eigen::Vector3d delta = poses[i - 1].topRightCorner<3, 1>() - poses[i].topRightCorner<3, 1>();
    const float dx = static_cast<float>(delta.x()), dy = static_cast<float>(delta.y()),
                dz = static_cast<float>(delta.z());
    d[i] = d[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return d;
}

// The devkit's rotationError and translationError of E (computed in double): float
// diagonal, d = 0.5 (a + b + c - 1) in double stored as float, acos of the clamped float.
float devkitRotationError(const Eigen::Matrix4d& e) {
  const float a = static_cast<float>(e(0, 0)), b = static_cast<float>(e(1, 1)), c = static_cast<float>(e(2, 2));
  const float d = static_cast<float>(0.5 * (a + b + c - 1.0));
  return std::acos(std::max(std::min(d, 1.0f), -1.0f));
}
float devkitTranslationError(const Eigen::Matrix4d& e) {
  const float dx = static_cast<float>(e(0, 3)), dy = static_cast<float>(e(1, 3)), dz = static_cast<float>(e(2, 3));
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}
}  // namespace

DriftResult computeKittiDrift(const std::vector<Eigen::Matrix4d>& ground_truth,
                              const std::vector<Eigen::Matrix4d>& estimate, const DriftOptions& options) {
  checkSameSize(ground_truth, estimate, "KITTI drift");
  if (options.step == 0) throw Error("KITTI drift: the start-frame step must be >= 1");
  if (options.lengths.empty()) throw Error("KITTI drift: no segment lengths");
  for (double length : options.lengths)
    if (!(length > 0)) throw Error("KITTI drift: segment lengths must be > 0 m, got " + formatNumber(length));
  DriftResult r;
  r.options = options;
  std::vector<double>& lengths = r.options.lengths;
  std::sort(lengths.begin(), lengths.end());
  lengths.erase(std::unique(lengths.begin(), lengths.end()), lengths.end());
  const std::vector<float> d = devkitDistances(ground_truth);
  r.path_length = d.empty() ? 0.0 : d.back();
  // Sums in float in the devkit's order (saveStats), each error divided in float.
  float t_sum = 0, r_sum = 0;
  for (std::size_t first = 0; first < ground_truth.size(); first += options.step) {
    for (double length : lengths) {
      const float len = static_cast<float>(length);
      // The devkit's lastFrameFromSegmentLength: the first pose strictly beyond the length.
      const float end = d[first] + len;
      const auto it = std::upper_bound(d.begin() + first, d.end(), end);
      if (it == d.end()) continue;
      const std::size_t last = static_cast<std::size_t>(it - d.begin());
      const Eigen::Matrix4d e =
          relativeErrorAsWritten(ground_truth[first], ground_truth[last], estimate[first], estimate[last]);
      const float t_err = devkitTranslationError(e) / len, r_err = devkitRotationError(e) / len;
      t_sum += t_err;
      r_sum += r_err;
      r.segments.push_back({first, last, length, t_err, r_err});
    }
  }
  if (r.segments.empty()) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the ground-truth path (%.1f m) is not longer than the shortest segment (%g m)",
                  r.path_length, lengths.front());
    r.unavailable = buf;
    return r;
  }
  const float count = static_cast<float>(r.segments.size());
  r.translation_percent = 100.0 * static_cast<double>(t_sum / count);
  r.rotation_deg_per_100m = 100.0 * kDegreesPerRadian * static_cast<double>(r_sum / count);
  for (double length : lengths) {
    DriftLength per{length, 0, 0, 0};
    float t = 0, rot = 0;
    for (const DriftSegment& s : r.segments) {
      if (s.length != length) continue;
      ++per.segments;
      t += static_cast<float>(s.translation_error);
      rot += static_cast<float>(s.rotation_error);
    }
    if (per.segments == 0) continue;
    const float n = static_cast<float>(per.segments);
    per.translation_percent = 100.0 * static_cast<double>(t / n);
    per.rotation_deg_per_100m = 100.0 * kDegreesPerRadian * static_cast<double>(rot / n);
    r.per_length.push_back(per);
  }
  return r;
}

}  // namespace lidarloc::evaluation
