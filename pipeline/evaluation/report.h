#pragma once
// The evaluation's outputs: metrics.json (every number, with its unit and the options
// used), metrics.csv and metrics.md (the thesis' Table 6.1 layout: one row per metric,
// one column per method), and per method its per-frame errors, drift segments and the
// associated trajectories as standard TUM/KITTI files.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/common/atomic_output.h"
#include "pipeline/evaluation/evaluation.h"

namespace lidarloc::evaluation {

nlohmann::json evaluationJson(const Evaluation& evaluation);
// Table rows as in metricsMarkdown, numbers at full precision; empty where not available.
std::string metricsCsv(const Evaluation& evaluation);
// The comparison table followed by notes (options, conventions, warnings).
std::string metricsMarkdown(const Evaluation& evaluation);
// frame_id,timestamp,error_x_m,...,error_yaw_rad,ate_translation_m,ate_rotation_deg
std::string perFrameCsv(const MethodEvaluation& method);
std::string driftSegmentsCsv(const MethodEvaluation& method);

// A method's folder name inside the output directory (file-system safe, unique).
std::string methodFolderName(const Evaluation& evaluation, std::size_t method_index);

// Writes everything into dir atomically (nothing there unless all of it was written):
//   metrics.json, metrics.csv, metrics.md,
//   <method>/per_frame.csv, <method>/drift_segments.csv,
//   <method>/estimate_kitti.txt, <method>/groundtruth_kitti.txt (associated poses,
//   estimate unaligned), and the same as _tum.txt when the poses have times.
void writeEvaluation(const Evaluation& evaluation, const std::filesystem::path& dir, const OutputPolicy& policy);

}  // namespace lidarloc::evaluation
