#include "pipeline/evaluation/report.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <set>

#include "lidarloc/version.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/text_lines.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::evaluation {
namespace fs = std::filesystem;
namespace {

constexpr const char* kThesisPairStatement =
    "thesis pair files AAAAAA-BBBBBB.txt: T maps source A's points into target B's frame (p_B = T p_A), so "
    "T = inv(P_B) P_A and the chain is P_B = P_A inv(T), started at the ground-truth pose of the first source frame; "
    "for a left-handed (CARLA) recording T is first conjugated by S = diag(1,-1,1)";
constexpr const char* kErrorSignStatement = "errors are estimate - ground truth";

std::string format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}
std::string brief(double v) { return format("%.4g", v); }
std::string precise(double v) { return format("%.9g", v); }

double pathLength(const std::vector<Pose>& poses) {
  const std::vector<double> d = pathDistances(poses);
  return d.empty() ? 0.0 : d.back();
}

std::string lengthsText(const std::vector<double>& lengths) {
  std::string s;
  for (double l : lengths) s += (s.empty() ? "" : ",") + format("%g", l);
  return s;
}

// A table cell: a number, or a text saying why there is none.
struct Cell {
  std::optional<double> value;
  std::string text;
};
// Which value of a row is best: the smallest error, the highest rate; counts have none.
enum class Best { Lowest, Highest, None };
struct Row {
  std::string label, unit;
  std::function<Cell(const MethodEvaluation&)> cell;
  Best best = Best::Lowest;
};

std::string failureText(const MethodEvaluation& m) {
  if (!m.run || !m.run->has_frames_csv) {
    if (m.run && m.run->failures) return std::to_string(*m.run->failures) + " failures (run.json)";
    return "n/a (no frames.csv)";
  }
  const RunSummary& r = *m.run;
  if (r.flagged == 0 && r.not_converged == 0) return "none of " + std::to_string(r.frames);
  std::string reasons;
  for (const auto& [reason, count] : r.flag_reasons)
    reasons += (reasons.empty() ? "" : ", ") + reason + " " + std::to_string(count);
  std::string text = std::to_string(r.flagged) + " flagged of " + std::to_string(r.frames);
  if (!reasons.empty()) text += " (" + reasons + ")";
  if (r.not_converged) text += "; " + std::to_string(r.not_converged) + " not converged";
  return text;
}

std::vector<Row> tableRows(const Evaluation& e) {
  std::vector<Row> rows;
  const char* axis_labels[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
  for (int axis = 0; axis < 6; ++axis)
    rows.push_back({std::string("AM") + axis_labels[axis], axis < 3 ? "m" : "rad", [axis](const MethodEvaluation& m) {
                      return Cell{m.thesis.mean_absolute[axis], ""};
                    }});
  for (int axis = 0; axis < 6; ++axis)
    rows.push_back(
        {std::string("MSE") + axis_labels[axis], axis < 3 ? "m^2" : "rad^2", [axis](const MethodEvaluation& m) {
           return Cell{m.thesis.mean_squared[axis], ""};
         }});
  const std::string align = alignmentModeName(e.options.alignment);
  rows.push_back({"ATE RMSE (" + align + ")", "m", [](const MethodEvaluation& m) {
                    return Cell{m.ate.translation.rmse, ""};
                  }});
  rows.push_back({"ATE max (" + align + ")", "m", [](const MethodEvaluation& m) {
                    return Cell{m.ate.translation.max, ""};
                  }});
  rows.push_back({"ATE rotation RMSE (" + align + ")", "deg", [](const MethodEvaluation& m) {
                    return Cell{m.ate.rotation.rmse * kDegreesPerRadian, ""};
                  }});
  const std::string delta = format("%g", e.options.rpe.delta) + " " + deltaUnitName(e.options.rpe.unit);
  auto rpe = [](bool rotation) {
    return [rotation](const MethodEvaluation& m) {
      if (!m.rpe.available()) return Cell{std::nullopt, "n/a"};
      return Cell{rotation ? m.rpe.rotation.rmse * kDegreesPerRadian : m.rpe.translation.rmse, ""};
    };
  };
  rows.push_back({"RPE RMSE (delta " + delta + ")", "m", rpe(false)});
  rows.push_back({"RPE rotation RMSE (delta " + delta + ")", "deg", rpe(true)});
  auto drift = [](bool rotation) {
    return [rotation](const MethodEvaluation& m) {
      if (!m.drift.available()) return Cell{std::nullopt, "n/a (path " + format("%.1f", m.drift.path_length) + " m)"};
      return Cell{rotation ? m.drift.rotation_deg_per_100m : m.drift.translation_percent, ""};
    };
  };
  rows.push_back({"KITTI drift translation", "%", drift(false)});
  rows.push_back({"KITTI drift rotation", "deg/100 m", drift(true)});
  rows.push_back({"Hz", "Hz",
                  [](const MethodEvaluation& m) {
                    if (m.run && m.run->hz) return Cell{*m.run->hz, ""};
                    return Cell{std::nullopt, "n/a (no run.json)"};
                  },
                  Best::Highest});
  rows.push_back({"poses evaluated", "",
                  [](const MethodEvaluation& m) {
                    return Cell{std::nullopt, std::to_string(m.association.size()) + " of " +
                                                  std::to_string(m.association.estimate_poses)};
                  },
                  Best::None});
  rows.push_back({"failed/flagged frames", "",
                  [](const MethodEvaluation& m) {
                    return Cell{std::nullopt, failureText(m)};
                  },
                  Best::None});
  return rows;
}

// The best value of a row as printed (so that equal printed values are all marked), when
// at least two methods have a value to compare.
std::optional<std::string> bestOf(const std::vector<Cell>& cells, Best best) {
  std::optional<double> winner;
  int values = 0;
  for (const Cell& c : cells) {
    if (!c.value || !std::isfinite(*c.value)) continue;
    ++values;
    if (!winner || (best == Best::Lowest ? *c.value < *winner : *c.value > *winner)) winner = c.value;
  }
  if (best == Best::None || values < 2) return std::nullopt;
  return brief(*winner);
}

nlohmann::json statisticsJson(const Statistics& s, double scale) {
  return {{"count", s.count},     {"rmse", s.rmse * scale}, {"mean", s.mean * scale}, {"median", s.median * scale},
          {"std", s.std * scale}, {"min", s.min * scale},   {"max", s.max * scale}};
}

constexpr const char* kRigidPosesStatement =
    "rigid poses: a KITTI file's rotations replaced by the nearest rotation (SVD), TUM quaternions normalized";

double largestRotationDeviation(const std::vector<Eigen::Matrix4d>& matrices) {
  double largest = 0;
  for (const Eigen::Matrix4d& m : matrices) {
    const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
    largest = std::max(largest, (r.transpose() * r - Eigen::Matrix3d::Identity()).norm());
  }
  return largest;
}

nlohmann::json methodJson(const Evaluation& e, std::size_t index) {
  const MethodEvaluation& m = e.methods[index];
  nlohmann::json j;
  j["method"] = m.method;
  j["folder"] = methodFolderName(e, index);
  j["source"] = {{"path", m.estimate.source.string()}, {"description", m.estimate.description}};
  const Association& a = m.association;
  j["association"] = {{"mode", associationModeName(a.mode)},
                      {"matched_poses", a.size()},
                      {"estimate_poses", a.estimate_poses},
                      {"ground_truth_poses", a.ground_truth_poses}};
  if (a.mode == AssociationMode::Timestamp) j["association"]["largest_time_difference_s"] = a.largest_time_difference;
  if (!m.matched.ids.empty())
    j["association"]["frame_ids"] = {{"first", m.matched.ids.front()}, {"last", m.matched.ids.back()}};

  const Alignment& al = m.alignment;
  nlohmann::json rotation = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rotation.push_back({al.rotation(r, 0), al.rotation(r, 1), al.rotation(r, 2)});
  j["alignment"] = {{"mode", alignmentModeName(al.mode)},
                    {"rotation", rotation},
                    {"translation_m", {al.translation.x(), al.translation.y(), al.translation.z()}},
                    {"scale", al.scale},
                    {"warnings", al.warnings}};

  nlohmann::json thesis = {{"poses", m.matched.size()},
                           {"reads", kRigidPosesStatement},
                           {"alignment", alignmentModeName(al.mode)},
                           {"formulas", "AM = 1/n sum |e_i|, MSE = 1/n sum e_i^2 over all associated absolute poses"},
                           {"angle_wrap", kAngleWrapStatement}};
  for (int axis = 0; axis < 6; ++axis) {
    const bool angle = axis >= 3;
    thesis[kThesisAxisNames[axis]] = {{angle ? "am_rad" : "am_m", m.thesis.mean_absolute[axis]},
                                      {angle ? "mse_rad2" : "mse_m2", m.thesis.mean_squared[axis]}};
  }
  j["thesis"] = thesis;

  j["ate"] = {{"alignment", alignmentModeName(al.mode)},
              {"reads", kRigidPosesStatement},
              {"translation_m", statisticsJson(m.ate.translation, 1.0)},
              {"rotation_deg", statisticsJson(m.ate.rotation, kDegreesPerRadian)}};

  nlohmann::json rpe = {{"delta", m.rpe.options.delta},
                        {"delta_unit", deltaUnitName(m.rpe.options.unit)},
                        {"reads", kRigidPosesStatement},
                        {"available", m.rpe.available()}};
  if (m.rpe.available()) {
    rpe["pairs"] = m.rpe.first.size();
    rpe["translation_m"] = statisticsJson(m.rpe.translation, 1.0);
    rpe["rotation_deg"] = statisticsJson(m.rpe.rotation, kDegreesPerRadian);
  } else {
    rpe["reason"] = m.rpe.unavailable;
  }
  j["rpe"] = rpe;

  const DriftResult& d = m.drift;
  std::vector<double> used;
  nlohmann::json per_length = nlohmann::json::array();
  for (const DriftLength& l : d.per_length) {
    used.push_back(l.length);
    per_length.push_back({{"length_m", l.length},
                          {"segments", l.segments},
                          {"translation_error_percent", l.translation_percent},
                          {"rotation_error_deg_per_100m", l.rotation_deg_per_100m}});
  }
  nlohmann::json drift = {{"definition",
                           "KITTI odometry devkit: every step-th frame starts segments of each length "
                           "along the ground-truth path; E = inv(inv(Pe[a]) Pe[b]) * (inv(Pg[a]) "
                           "Pg[b]); t_err = |t(E)| / length, r_err = angle(R(E)) / length; means over "
                           "all segments (the devkit's plots use only lengths with >= 3 segments)"},
                          {"precision",
                           "float32 as the devkit: path distances, per-segment errors (acos of a "
                           "clamped float) and their means; E in float64"},
                          {"reads",
                           "the poses as their files wrote them: a KITTI file's 3x4 values with their rotations "
                           "not corrected, inverted with a general 4x4 inverse, as the devkit does (other "
                           "sources hold exact rotations)"},
                          {"largest_rotation_deviation_as_written",
                           {{"ground_truth", largestRotationDeviation(m.matched.ground_truth_as_written)},
                            {"estimate", largestRotationDeviation(m.matched.estimate_as_written)},
                            {"measure", "max over poses of the Frobenius norm of R^T R - I"}}},
                          {"step_frames", d.options.step},
                          {"segment_lengths_requested_m", d.options.lengths},
                          {"segment_lengths_used_m", used},
                          {"ground_truth_path_m", d.path_length},
                          {"available", d.available()},
                          {"segments", d.segments.size()}};
  if (d.available()) {
    drift["translation_error_percent"] = d.translation_percent;
    drift["rotation_error_deg_per_100m"] = d.rotation_deg_per_100m;
    drift["devkit_stats"] = {{"t_err_fraction", d.translation_percent / 100.0},
                             {"r_err_rad_per_m", d.rotation_deg_per_100m / 100.0 * kRadiansPerDegree}};
    drift["per_length"] = per_length;
  } else {
    drift["reason"] = d.unavailable;
  }
  j["kitti_drift"] = drift;

  j["path_length_m"] = {{"ground_truth", pathLength(m.matched.ground_truth)},
                        {"estimate", pathLength(m.matched.estimate)}};
  if (m.run) {
    const RunSummary& r = *m.run;
    nlohmann::json run = {{"run_json", r.has_run_json}, {"frames_csv", r.has_frames_csv}};
    auto optional = [&](const char* key, const auto& value) {
      run[key] = value ? nlohmann::json(*value) : nlohmann::json(nullptr);
    };
    optional("hz", r.hz);
    optional("median_ms", r.median_ms);
    optional("mean_ms", r.mean_ms);
    optional("failures", r.failures);
    if (r.has_frames_csv) {
      run["frames"] = r.frames;
      run["flagged_frames"] = r.flagged;
      run["not_converged_frames"] = r.not_converged;
      run["flag_reasons"] = r.flag_reasons;
      run["flagged_frame_ids"] = r.flagged_ids;
    }
    j["run"] = run;
  }
  j["warnings"] = m.warnings;
  return j;
}

std::string sanitized(const std::string& name) {
  std::string s;
  for (char c : name) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  if (s.empty() || s == "." || s == "..") s = "method";
  return s;
}

}  // namespace

std::string methodFolderName(const Evaluation& e, std::size_t index) {
  std::set<std::string> taken = {"metrics.json", "metrics.csv", "metrics.md"};
  std::string name;
  for (std::size_t i = 0; i <= index; ++i) {
    const std::string base = sanitized(e.methods[i].method);
    name = base;
    for (int k = 2; taken.count(name); ++k) name = base + "-" + std::to_string(k);
    taken.insert(name);
  }
  return name;
}

nlohmann::json evaluationJson(const Evaluation& e) {
  const GroundTruth& gt = e.ground_truth;
  nlohmann::json j;
  j["lidarloc_version"] = kVersion;
  j["ground_truth"] = {{"path", gt.trajectory.source.string()},
                       {"layout", gt.layout},
                       {"description", gt.trajectory.description},
                       {"poses", gt.trajectory.size()},
                       {"path_length_m", pathLength(gt.trajectory.poses)},
                       {"conventions", gt.conventions}};
  const EvaluationOptions& o = e.options;
  j["options"] = {{"alignment", alignmentModeName(o.alignment)},
                  {"association",
                   {{"mode", associationModeName(o.association.mode)},
                    {"t_max_diff_s", o.association.max_time_difference},
                    {"min_matches", o.association.min_matches}}},
                  {"rpe", {{"delta", o.rpe.delta}, {"delta_unit", deltaUnitName(o.rpe.unit)}}},
                  {"kitti_drift", {{"segment_lengths_m", o.drift.lengths}, {"step_frames", o.drift.step}}}};
  j["conventions"] = {
      {"angle_wrap", kAngleWrapStatement},
      {"euler_angles", kEulerStatement},
      {"error_sign", kErrorSignStatement},
      {"alignment",
       "applied to the estimate before the thesis metrics, ATE and RPE (sim3 scale included); the KITTI "
       "drift uses the unaligned estimate, as the devkit"},
      {"units", "metres and radians unless a key says otherwise (_deg, _percent, _deg_per_100m)"},
      {"thesis_pairs", kThesisPairStatement}};
  j["methods"] = nlohmann::json::array();
  for (std::size_t i = 0; i < e.methods.size(); ++i) j["methods"].push_back(methodJson(e, i));
  return j;
}

std::string metricsCsv(const Evaluation& e) {
  std::string csv = "metric,unit";
  for (const MethodEvaluation& m : e.methods) csv += "," + csvField(m.method);
  csv += "\n";
  for (const Row& row : tableRows(e)) {
    csv += csvField(row.label) + "," + csvField(row.unit);
    for (const MethodEvaluation& m : e.methods) {
      const Cell c = row.cell(m);
      csv += "," + (c.value ? precise(*c.value) : (row.unit.empty() ? csvField(c.text) : std::string()));
    }
    csv += "\n";
  }
  return csv;
}

std::string metricsMarkdown(const Evaluation& e) {
  std::string md = "| metric | unit |";
  std::string rule = "|---|---|";
  for (const MethodEvaluation& m : e.methods) {
    md += " " + m.method + " |";
    rule += "---:|";
  }
  md += "\n" + rule + "\n";
  for (const Row& row : tableRows(e)) {
    md += "| " + row.label + " | " + row.unit + " |";
    std::vector<Cell> cells;
    for (const MethodEvaluation& m : e.methods) cells.push_back(row.cell(m));
    const std::optional<std::string> best = bestOf(cells, row.best);
    for (const Cell& c : cells) {
      const std::string text = c.value ? brief(*c.value) : c.text;
      md += " " + (best && c.value && text == *best ? "**" + text + "**" : text) + " |";
    }
    md += "\n";
  }
  if (e.methods.size() > 1) md += "\nThe best value of each row is in bold.\n";
  const GroundTruth& gt = e.ground_truth;
  md += "\nGround truth: " + gt.trajectory.source.string() + " (" + gt.trajectory.description + ", " +
        std::to_string(gt.trajectory.size()) + " poses, path " + format("%.2f", pathLength(gt.trajectory.poses)) +
        " m).\n\n";
  md += "- Alignment: " + std::string(alignmentModeName(e.options.alignment)) +
        ", applied before AM/MSE, ATE and RPE; the KITTI drift uses the unaligned estimate, as the devkit.\n";
  md += "- " + std::string(kAngleWrapStatement) + "; " + kErrorSignStatement + ".\n";
  md += "- Euler angles: " + std::string(kEulerStatement) + ".\n";
  md += "- AM and MSE are over all associated absolute poses (the first included).\n";
  md +=
      "- KITTI drift: devkit definition and precision (float32 distances, errors and means, as "
      "evaluate_odometry.cpp), on the poses as their files wrote them (rotations not corrected, general "
      "inverse); the other metrics on rigid poses (rotations made exact); a segment starts every " +
      std::to_string(e.options.drift.step) + "th frame; lengths requested " + lengthsText(e.options.drift.lengths) +
      " m.\n";
  for (const MethodEvaluation& m : e.methods) {
    md += "\n**" + m.method + "**: " + m.estimate.description + " (" + m.estimate.source.string() +
          "); associated by " + associationModeName(m.association.mode) + ", " + std::to_string(m.association.size()) +
          " poses";
    if (m.alignment.mode == AlignmentMode::Sim3) md += "; sim3 scale " + brief(m.alignment.scale);
    if (m.drift.available()) {
      std::vector<double> used;
      for (const DriftLength& l : m.drift.per_length) used.push_back(l.length);
      md +=
          "; drift lengths used " + lengthsText(used) + " m (" + std::to_string(m.drift.segments.size()) + " segments)";
    }
    md += ".\n";
    for (const std::string& w : m.warnings) md += "- warning: " + w + "\n";
  }
  return md;
}

std::string perFrameCsv(const MethodEvaluation& m) {
  std::string csv =
      "frame_id,timestamp,error_x_m,error_y_m,error_z_m,error_roll_rad,error_pitch_rad,error_yaw_rad,"
      "ate_translation_m,ate_rotation_deg\n";
  for (std::size_t i = 0; i < m.matched.size(); ++i) {
    csv += std::to_string(m.matched.ids[i]) + "," +
           (m.matched.timestamps.empty() ? std::string() : format("%.9f", m.matched.timestamps[i]));
    for (double v : m.thesis.errors[i]) csv += "," + precise(v);
    csv +=
        "," + precise(m.ate.translation_errors[i]) + "," + precise(m.ate.rotation_errors[i] * kDegreesPerRadian) + "\n";
  }
  return csv;
}

std::string driftSegmentsCsv(const MethodEvaluation& m) {
  std::string csv = "first_frame_id,last_frame_id,length_m,translation_error_percent,rotation_error_deg_per_100m\n";
  for (const DriftSegment& s : m.drift.segments)
    csv += std::to_string(m.matched.ids[s.first]) + "," + std::to_string(m.matched.ids[s.last]) + "," +
           format("%g", s.length) + "," + precise(100.0 * s.translation_error) + "," +
           precise(100.0 * kDegreesPerRadian * s.rotation_error) + "\n";
  return csv;
}

void writeEvaluation(const Evaluation& e, const fs::path& dir, const OutputPolicy& policy) {
  AtomicDirectory out(dir, policy);
  writeFileAtomically(out.path() / "metrics.json", dumpJson(evaluationJson(e)));
  writeFileAtomically(out.path() / "metrics.csv", metricsCsv(e));
  writeFileAtomically(out.path() / "metrics.md", metricsMarkdown(e));
  for (std::size_t i = 0; i < e.methods.size(); ++i) {
    const MethodEvaluation& m = e.methods[i];
    const fs::path method_dir = out.path() / methodFolderName(e, i);
    fs::create_directories(method_dir);
    writeFileAtomically(method_dir / "per_frame.csv", perFrameCsv(m));
    writeFileAtomically(method_dir / "drift_segments.csv", driftSegmentsCsv(m));
    Trajectory estimate{
        m.method,      m.estimate.source,   "associated estimate", m.matched.estimate, m.matched.estimate_as_written,
        m.matched.ids, m.matched.timestamps};
    Trajectory ground_truth{"ground truth",         e.ground_truth.trajectory.source,  "associated ground truth",
                            m.matched.ground_truth, m.matched.ground_truth_as_written, m.matched.ids,
                            m.matched.timestamps};
    writeKittiTrajectory(method_dir / "estimate_kitti.txt", estimate);
    writeKittiTrajectory(method_dir / "groundtruth_kitti.txt", ground_truth);
    if (!m.matched.timestamps.empty()) {
      writeTumTrajectory(method_dir / "estimate_tum.txt", estimate);
      writeTumTrajectory(method_dir / "groundtruth_tum.txt", ground_truth);
    }
  }
  out.commit();
}

}  // namespace lidarloc::evaluation
