#include "app/viewer/run_data.h"

#include <algorithm>

#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/evaluation/evaluation.h"
#include "pipeline/evaluation/report.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/results/loops_csv.h"

namespace lidarloc::viewer {
namespace fs = std::filesystem;
namespace {

nlohmann::json readJsonIfPresent(const fs::path& path) {
  if (!fs::exists(path)) return nullptr;
  return readJsonFile(path);
}

bool isMethodFolder(const fs::path& dir) { return fs::is_regular_file(dir / "poses_kitti.txt"); }

MethodResults readMethod(const fs::path& folder) {
  MethodResults run;
  run.folder = folder;
  run.name = fs::absolute(folder).lexically_normal().filename().string();
  run.poses = readKittiPoses(folder / "poses_kitti.txt");
  if (fs::exists(folder / "frames.csv")) {
    run.reports = readFrameReports(folder / "frames.csv");
    if (run.reports.size() != run.poses.size())
      throw InputError(folder / "frames.csv", "has " + std::to_string(run.reports.size()) + " rows but " +
                                                  (folder / "poses_kitti.txt").string() + " has " +
                                                  std::to_string(run.poses.size()) + " poses");
  }
  run.run_info = readJsonIfPresent(folder / "run.json");
  if (run.run_info.is_object() && run.run_info.value("method", "") != "") run.name = run.run_info["method"];
  const fs::path loops = folder / "loops.csv";
  if (fs::exists(loops))
    for (const results::LoopRow& loop : results::readLoopsCsv(loops)) {
      if (!loop.accepted) continue;
      if (loop.query_frame >= run.poses.size() || loop.match_frame >= run.poses.size())
        throw InputError(loops, "a loop between frames " + std::to_string(loop.query_frame) + " and " +
                                    std::to_string(loop.match_frame) + ", and " +
                                    (folder / "poses_kitti.txt").string() + " has " + std::to_string(run.poses.size()) +
                                    " poses");
      run.loop_closures.emplace_back(loop.query_frame, loop.match_frame);
    }
  return run;
}

// The recording a run was made on, as run.json names it, when that folder exists.
fs::path recordingOfRun(const MethodResults& run) {
  if (!run.run_info.is_object()) return {};
  const auto rec = run.run_info.find("recording");
  if (rec == run.run_info.end() || !rec->is_object() || !rec->contains("path") || !(*rec)["path"].is_string())
    return {};
  const fs::path p = (*rec)["path"].get<std::string>();
  return fs::is_directory(p) || (fs::exists(p) && isBagPath(p)) ? p : fs::path();
}

// metrics.json of `lidarloc eval`: the one given, else beside or below the results.
fs::path findMetrics(const fs::path& results, const fs::path& given) {
  if (!given.empty()) {
    const fs::path file = fs::is_directory(given) ? given / "metrics.json" : given;
    if (!fs::is_regular_file(file)) throw InputError(file, "not found (expected metrics.json of `lidarloc eval`)");
    return file;
  }
  for (const fs::path& candidate : {results / "metrics.json", results / "eval" / "metrics.json"})
    if (!results.empty() && fs::is_regular_file(candidate)) return candidate;
  return {};
}

// Evaluates the methods against the recording's ground truth with the evaluation's
// defaults, as `lidarloc eval` would; failures are reported in the panel, not fatal.
void evaluateHere(ViewerData& data, const fs::path& results, bool table_from_file) {
  try {
    // The recording already open: opening a bag again would read all of it again.
    const evaluation::Evaluation e = evaluation::evaluate({results}, evaluation::groundTruthOf(*data.recording), {});
    if (!table_from_file) {
      data.metrics = evaluation::evaluationJson(e);
      data.metrics_source = "computed here with lidarloc eval's defaults (alignment " +
                            std::string(evaluation::alignmentModeName(e.options.alignment)) + ")";
    }
    for (const MethodResults& run : data.methods) {
      std::vector<double> errors(data.frameCount(), std::nan(""));
      for (const evaluation::MethodEvaluation& m : e.methods) {
        if (m.method != run.name) continue;
        for (std::size_t k = 0; k < m.association.size(); ++k)
          if (m.association.ground_truth_index[k] < errors.size())
            errors[m.association.ground_truth_index[k]] = m.ate.translation_errors[k];
      }
      data.ate_errors.push_back(std::move(errors));
    }
  } catch (const Error& e) {
    data.evaluation_error = e.what();
    data.ate_errors.clear();
  }
}

}  // namespace

std::vector<FrameReport> readFrameReports(const fs::path& path) {
  results::FramesTable table = results::readFramesCsv(path);
  // Every column but "start", which runs of older versions lack.
  for (const char* column : results::kFrameColumns)
    if (std::string(column) != "start" && !table.has(column))
      throw InputError(path, 1, std::string("header lacks the column '") + column + "'");
  return std::move(table.rows);
}

bool ViewerData::hasScans() const {
  return recording && recording->size() > 0 && !recording->frames().front().scan_path.empty();
}

ViewerData loadViewerData(const fs::path& results, const fs::path& recording, const fs::path& metrics,
                          const fs::path& prior_map) {
  ViewerData data;
  fs::path recording_path = recording;
  if (!results.empty() && fs::exists(results) && isBagPath(results)) {
    if (!recording_path.empty()) throw InputError(results, "is a recording (a ROS bag), not results of `lidarloc run`");
    recording_path = results;  // a recording alone
  } else if (!results.empty()) {
    if (!fs::is_directory(results)) throw InputError(results, "not found or not a folder");
    if (isMethodFolder(results)) {
      data.methods.push_back(readMethod(results));
    } else {
      std::vector<fs::path> folders;
      for (const auto& entry : fs::directory_iterator(results))
        if (entry.is_directory() && isMethodFolder(entry.path())) folders.push_back(entry.path());
      std::sort(folders.begin(), folders.end());
      for (const fs::path& f : folders) data.methods.push_back(readMethod(f));
    }
    if (data.methods.empty()) {
      if (!recording_path.empty())
        throw InputError(results, "holds no method results (expected <method>/poses_kitti.txt from `lidarloc run`)");
      recording_path = results;  // a recording alone
    }
  }
  if (recording_path.empty())
    for (const MethodResults& m : data.methods)
      if (recording_path.empty()) recording_path = recordingOfRun(m);
  if (!recording_path.empty()) data.recording = Recording::open(recording_path);

  if (data.recording) {
    for (const FrameInfo& f : data.recording->frames()) data.timestamps.push_back(f.timestamp);
    if (data.recording->hasGroundTruth())
      for (const FrameInfo& f : data.recording->frames()) data.reference.push_back(*f.ground_truth);
  } else if (!data.methods.empty()) {
    const MethodResults& first = data.methods.front();
    const fs::path tum = first.folder / "poses_tum.txt";
    if (fs::exists(tum)) {
      for (const StampedPose& s : readTumPoses(tum)) data.timestamps.push_back(s.timestamp);
    } else if (!first.reports.empty()) {
      for (const FrameReport& r : first.reports) data.timestamps.push_back(r.timestamp);
    } else {
      for (std::size_t i = 0; i < first.poses.size(); ++i) data.timestamps.push_back(i * 0.1);
    }
    if (data.timestamps.size() != first.poses.size())
      throw InputError(tum, "has " + std::to_string(data.timestamps.size()) + " poses but poses_kitti.txt has " +
                                std::to_string(first.poses.size()));
  }
  for (const MethodResults& m : data.methods)
    if (m.poses.size() != data.frameCount())
      throw InputError(m.folder / "poses_kitti.txt",
                       "has " + std::to_string(m.poses.size()) + " poses but " +
                           (data.recording ? "the recording " + data.recording->root().string() + " has "
                                           : std::string("the first method has ")) +
                           std::to_string(data.frameCount()) + " frames");
  if (data.frameCount() == 0)
    throw InputError(results.empty() ? recording_path : results, "nothing to show: no frames");

  if (!prior_map.empty()) {
    readPriorMapInfo(prior_map);  // InputError naming the file when it is no map
    data.prior_map = prior_map;
  } else {
    for (const MethodResults& m : data.methods) {
      const std::optional<fs::path> named = priorMapOfRun(m.run_info);
      if (data.prior_map.empty() && named && isPriorMapFolder(*named)) data.prior_map = *named;
    }
  }

  const fs::path metrics_file = findMetrics(data.methods.empty() ? fs::path() : results, metrics);
  if (!metrics_file.empty()) {
    data.metrics = readJsonIfPresent(metrics_file);
    if (!data.metrics.is_object() || !data.metrics.contains("methods") || !data.metrics["methods"].is_array())
      throw InputError(metrics_file, "is not metrics.json of `lidarloc eval` (no \"methods\" list)");
    data.metrics_source = "from " + metrics_file.string();
  }
  if (!data.methods.empty() && data.hasReference()) evaluateHere(data, results, !metrics_file.empty());
  return data;
}

}  // namespace lidarloc::viewer
