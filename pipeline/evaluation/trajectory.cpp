#include "pipeline/evaluation/trajectory.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <regex>
#include <unordered_map>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "pipeline/results/frames_csv.h"
#include "pipeline/results/loops_csv.h"

namespace lidarloc::evaluation {
namespace fs = std::filesystem;
namespace {

const std::regex kPairFileName(R"(\d+-\d+\.txt)");

std::string pairFileName(const ThesisPairResult& pair) {
  char name[64];
  std::snprintf(name, sizeof name, "%06lld-%06lld.txt", static_cast<long long>(pair.source_id),
                static_cast<long long>(pair.target_id));
  return name;
}

bool hasPairFiles(const fs::path& folder) {
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && std::regex_match(name, kPairFileName)) return true;
  }
  return false;
}

bool isMethodFolder(const fs::path& folder) {
  return fs::exists(folder / "poses_kitti.txt") || fs::exists(folder / "poses_tum.txt") ||
         fs::exists(folder / "run.json") || fs::is_directory(folder / "pairs");
}

// What the evaluation takes from frames.csv (read by pipeline/results).
struct FramesCsv {
  std::vector<std::int64_t> ids;
  std::vector<double> timestamps;  // empty when the file has no timestamp column
  std::vector<results::FrameRow> rows;
};

FramesCsv readFramesCsv(const fs::path& file) {
  results::FramesTable table = results::readFramesCsv(file);
  FramesCsv csv;
  for (const results::FrameRow& r : table.rows) {
    csv.ids.push_back(r.frame_id);
    if (table.has("timestamp")) csv.timestamps.push_back(r.timestamp);
  }
  csv.rows = std::move(table.rows);
  return csv;
}

std::optional<double> jsonNumber(const nlohmann::json& object, const char* key) {
  if (!object.is_object() || !object.contains(key) || !object[key].is_number()) return std::nullopt;
  return object[key].get<double>();
}

std::string methodName(const fs::path& folder) {
  const fs::path run_json = folder / "run.json";
  if (fs::exists(run_json)) {
    const nlohmann::json run = readJsonFile(run_json);
    if (run.is_object() && run.contains("method") && run["method"].is_string()) return run["method"];
  }
  return fs::absolute(folder).lexically_normal().filename().string();
}

std::vector<StampedPose> readTumChecked(const fs::path& file) {
  if (detectTrajectoryFormat(file) != TrajectoryFormat::Tum)
    throw InputError(file, "expected TUM lines (timestamp tx ty tz qx qy qz qw)");
  return readTumPoses(file);
}

MethodEstimate loadMethodFolder(const fs::path& folder, const GroundTruth& ground_truth) {
  MethodEstimate estimate;
  estimate.run = readRunSummary(folder);
  Trajectory& t = estimate.trajectory;
  t.name = methodName(folder);
  t.source = folder;
  const fs::path kitti = folder / "poses_kitti.txt", tum = folder / "poses_tum.txt", csv = folder / "frames.csv";
  std::optional<FramesCsv> frames;
  if (fs::exists(csv)) frames = readFramesCsv(csv);
  auto checkCount = [&](const fs::path& file, std::size_t count, const fs::path& poses_file) {
    if (count != t.poses.size())
      throw InputError(file, "has " + std::to_string(count) + " frames but " + poses_file.filename().string() +
                                 " has " + std::to_string(t.poses.size()) + " poses");
  };
  if (fs::exists(kitti)) {
    if (detectTrajectoryFormat(kitti) != TrajectoryFormat::Kitti)
      throw InputError(kitti, "expected KITTI lines (12 numbers, row-major 3x4)");
    t.as_written = readKittiMatrices(kitti);
    t.poses = rigidPosesOf(t.as_written);
    if (frames) {
      checkCount(csv, frames->ids.size(), kitti);
      t.ids = frames->ids;
      t.timestamps = frames->timestamps;
      t.description = "lidarloc run: poses_kitti.txt, frame ids and times from frames.csv";
    } else if (fs::exists(tum)) {
      const std::vector<StampedPose> stamped = readTumChecked(tum);
      checkCount(tum, stamped.size(), kitti);
      for (const StampedPose& s : stamped) t.timestamps.push_back(s.timestamp);
      t.description = "lidarloc run: poses_kitti.txt, times from poses_tum.txt (no frames.csv)";
    } else {
      t.description = "lidarloc run: poses_kitti.txt only (no frame ids or times)";
    }
  } else if (fs::exists(tum)) {
    for (const StampedPose& s : readTumChecked(tum)) {
      t.poses.push_back(s.pose);
      t.timestamps.push_back(s.timestamp);
    }
    if (frames) {
      checkCount(csv, frames->ids.size(), tum);
      t.ids = frames->ids;
    }
    t.description = std::string("lidarloc run: poses_tum.txt") + (frames ? ", frame ids from frames.csv" : "");
  } else if (fs::is_directory(folder / "pairs")) {
    const std::string name = t.name;
    t = chainThesisPairs(readThesisPairFolder(folder / "pairs"), ground_truth, name, folder / "pairs");
  } else {
    throw InputError(folder, "method folder without poses_kitti.txt, poses_tum.txt or pairs/");
  }
  return estimate;
}

}  // namespace

Trajectory loadTrajectoryFile(const fs::path& file) {
  Trajectory t;
  t.name = file.stem().string();
  t.source = file;
  if (detectTrajectoryFormat(file) == TrajectoryFormat::Kitti) {
    t.as_written = readKittiMatrices(file);
    t.poses = rigidPosesOf(t.as_written);
    t.description = "KITTI 3x4 file (no frame ids or times: associated by line index)";
  } else {
    for (const StampedPose& s : readTumPoses(file)) {
      t.poses.push_back(s.pose);
      t.timestamps.push_back(s.timestamp);
    }
    t.description = "TUM file (associated by timestamp)";
  }
  return t;
}

bool isTrajectoryFile(const fs::path& path) { return fs::is_regular_file(path) && !isBagPath(path); }

GroundTruth loadGroundTruth(const fs::path& path, const RecordingOptions& options) {
  if (isTrajectoryFile(path)) {
    GroundTruth gt;
    gt.trajectory = loadTrajectoryFile(path);
    gt.layout = gt.trajectory.hasTimestamps() ? "tum-file" : "kitti-file";
    gt.conventions.push_back(
        "ground truth from a trajectory file: taken as sensor poses in a right-handed world frame");
    return gt;
  }
  return groundTruthOf(Recording::open(path, options));
}

GroundTruth groundTruthOf(const Recording& rec) {
  GroundTruth gt;
  const fs::path& path = rec.root();
  if (!rec.hasGroundTruth()) {
    const auto missing =
        std::count_if(rec.frames().begin(), rec.frames().end(), [](const FrameInfo& f) { return !f.ground_truth; });
    throw InputError(path, "recording has no ground-truth pose for " + std::to_string(missing) + " of its " +
                               std::to_string(rec.size()) + " frames");
  }
  gt.from_recording = true;
  gt.layout = layoutName(rec.layout());
  gt.native_frame_left_handed = rec.nativeFrameLeftHanded();
  gt.conventions = rec.conventions();
  Trajectory& t = gt.trajectory;
  t.name = "ground truth";
  t.source = path;
  t.description = std::string("recording (") + gt.layout + "): ground-truth sensor poses";
  const bool as_written = std::all_of(rec.frames().begin(), rec.frames().end(),
                                      [](const FrameInfo& f) { return f.ground_truth_as_written.has_value(); });
  for (const FrameInfo& f : rec.frames()) {
    t.poses.push_back(*f.ground_truth);
    if (as_written) t.as_written.push_back(*f.ground_truth_as_written);
    t.ids.push_back(f.id);
    t.timestamps.push_back(f.timestamp);
  }
  return gt;
}

RunSummary readRunSummary(const fs::path& folder) {
  RunSummary run;
  const fs::path run_json = folder / "run.json";
  if (fs::exists(run_json)) {
    const nlohmann::json json = readJsonFile(run_json);
    run.has_run_json = true;
    if (json.is_object() && json.contains("totals")) {
      const nlohmann::json& totals = json["totals"];
      run.hz = jsonNumber(totals, "hz");
      run.median_ms = jsonNumber(totals, "median_ms");
      run.mean_ms = jsonNumber(totals, "mean_ms");
      if (const auto failures = jsonNumber(totals, "failures")) run.failures = static_cast<long long>(*failures);
    }
    run.prior_map = priorMapOfRun(json);
  }
  const fs::path csv = folder / "frames.csv";
  std::optional<FramesCsv> frames;
  if (fs::exists(csv)) {
    frames = readFramesCsv(csv);
    run.has_frames_csv = true;
    run.frames = frames->ids.size();
    for (const results::FrameRow& r : frames->rows) {
      if (!r.converged) ++run.not_converged;
      if (!r.flagged) continue;
      ++run.flagged;
      run.flagged_ids.push_back(r.frame_id);
      ++run.flag_reasons[r.reason.empty() ? "unspecified" : r.reason];
    }
  }
  const fs::path loops = folder / "loops.csv";
  if (fs::exists(loops)) {
    if (!frames)
      throw InputError(loops, "names frames by their row in frames.csv, and " + csv.string() + " is missing");
    for (const results::LoopRow& loop : results::readLoopsCsv(loops)) {
      if (!loop.accepted) continue;
      if (loop.query_frame >= frames->ids.size() || loop.match_frame >= frames->ids.size())
        throw InputError(loops, "a loop between frames " + std::to_string(loop.query_frame) + " and " +
                                    std::to_string(loop.match_frame) + ", and frames.csv has " +
                                    std::to_string(frames->ids.size()) + " rows");
      run.loop_closures.emplace_back(frames->ids[loop.query_frame], frames->ids[loop.match_frame]);
    }
  }
  return run;
}

Trajectory chainThesisPairs(const std::vector<ThesisPairResult>& pairs, const GroundTruth& ground_truth,
                            const std::string& name, const fs::path& source) {
  if (pairs.empty()) throw InputError(source, "no AAAAAA-BBBBBB.txt pair results");
  const Trajectory& gt = ground_truth.trajectory;
  if (!gt.hasIds())
    throw InputError(source,
                     "thesis pair results are chained from the ground-truth pose of their first frame, so the "
                     "ground truth must have frame ids (a recording); " +
                         gt.source.string() + " is a " + gt.description);
  std::unordered_map<std::int64_t, std::size_t> gt_index;
  for (std::size_t i = 0; i < gt.ids.size(); ++i) gt_index.emplace(gt.ids[i], i);

  const std::int64_t first = pairs.front().source_id;
  const auto start = gt_index.find(first);
  if (start == gt_index.end())
    throw InputError(source / pairFileName(pairs.front()), "the chain starts at frame " + std::to_string(first) +
                                                               ", which has no ground-truth pose in " +
                                                               gt.source.string());
  Trajectory t;
  t.name = name;
  t.source = source;
  t.description =
      "thesis pair results chained from the ground-truth pose of frame " + std::to_string(first) +
      " as P_B = P_A * inv(T)" +
      (ground_truth.native_frame_left_handed ? ", T conjugated by S = diag(1,-1,1) (CARLA left-handed)" : "");
  Pose current = gt.poses[start->second];
  t.poses.push_back(current);
  t.ids.push_back(first);
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1, -1, 1).asDiagonal();
  for (const ThesisPairResult& pair : pairs) {
    const fs::path file = source / pairFileName(pair);
    if (pair.source_id != t.ids.back())
      throw InputError(file, "the chain is broken: the previous pair ended at frame " + std::to_string(t.ids.back()) +
                                 ", but no pair starts there");
    if (pair.target_id <= pair.source_id) throw InputError(file, "target frame must come after the source frame");
    const Eigen::Matrix4d& m = pair.transform;
    if (m.row(3).transpose() != Eigen::Vector4d(0, 0, 0, 1))
      throw InputError(file, "the last row of the transformation must be 0 0 0 1");
    const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
    if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-2 || r.determinant() < 0)
      throw InputError(file, "the 3x3 part of the transformation is not a rotation");
    Pose target_from_source = Pose::Identity();
    target_from_source.linear() = nearestRotation(r);
    target_from_source.translation() = m.topRightCorner<3, 1>();
    if (ground_truth.native_frame_left_handed) {
      target_from_source.linear() = mirror * target_from_source.linear() * mirror;
      target_from_source.translation() = mirror * target_from_source.translation();
    }
    current = current * target_from_source.inverse();
    t.poses.push_back(current);
    t.ids.push_back(pair.target_id);
  }
  // Times come from the ground truth; without one for every frame the chain has ids only.
  if (gt.hasTimestamps()) {
    for (const std::int64_t id : t.ids) {
      const auto it = gt_index.find(id);
      if (it == gt_index.end()) {
        t.timestamps.clear();
        break;
      }
      t.timestamps.push_back(gt.timestamps[it->second]);
    }
  }
  return t;
}

std::vector<MethodEstimate> loadEstimates(const fs::path& path, const GroundTruth& ground_truth) {
  if (!fs::exists(path)) throw InputError(path, "not found");
  if (fs::is_regular_file(path)) return {MethodEstimate{loadTrajectoryFile(path), std::nullopt}};
  if (!fs::is_directory(path)) throw InputError(path, "neither a file nor a folder");
  if (isLeftByInterruptedCommand(path))
    throw InputError(path,
                     "left by an interrupted lidarloc command, not results (the next command writing its "
                     "output finishes or undoes that; see the README, 'Recovering an interrupted command')");
  if (isMethodFolder(path)) return {loadMethodFolder(path, ground_truth)};
  if (hasPairFiles(path)) {
    const std::string name = fs::absolute(path).lexically_normal().filename().string();
    return {MethodEstimate{chainThesisPairs(readThesisPairFolder(path), ground_truth, name, path), std::nullopt}};
  }
  std::vector<fs::path> method_folders;
  for (const auto& entry : fs::directory_iterator(path)) {
    if (!entry.is_directory() || !isMethodFolder(entry.path())) continue;
    if (isLeftByInterruptedCommand(entry.path())) {
      std::fprintf(stderr,
                   "lidarloc: skipping %s: left by an interrupted lidarloc command, not results (the next command "
                   "writing that output finishes or undoes it)\n",
                   entry.path().c_str());
      continue;
    }
    method_folders.push_back(entry.path());
  }
  if (method_folders.empty())
    throw InputError(path,
                     "no estimates here: expected a `lidarloc run` output folder (method subfolders with "
                     "poses_kitti.txt, poses_tum.txt or pairs/), a method folder, a KITTI/TUM file, or a "
                     "folder of AAAAAA-BBBBBB.txt thesis pair results");
  std::sort(method_folders.begin(), method_folders.end());
  std::vector<MethodEstimate> estimates;
  for (const fs::path& folder : method_folders) estimates.push_back(loadMethodFolder(folder, ground_truth));
  return estimates;
}

void writeTumTrajectory(const fs::path& file, const Trajectory& trajectory) {
  if (trajectory.timestamps.size() != trajectory.poses.size())
    throw Error("cannot write the TUM file " + file.string() + ": trajectory '" + trajectory.name +
                "' has no timestamps");
  std::vector<StampedPose> stamped;
  stamped.reserve(trajectory.size());
  for (std::size_t i = 0; i < trajectory.size(); ++i)
    stamped.push_back({trajectory.timestamps[i], trajectory.poses[i]});
  writeTumPoses(file, stamped);
}

void writeKittiTrajectory(const fs::path& file, const Trajectory& trajectory) {
  if (trajectory.as_written.empty())
    writeKittiPoses(file, trajectory.poses);
  else
    writeKittiMatrices(file, trajectory.as_written);
}

}  // namespace lidarloc::evaluation
