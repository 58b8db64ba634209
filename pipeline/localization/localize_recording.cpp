// localizeRecording: every frame of a recording through a MapLocalizer, as a run.
#include <algorithm>
#include <chrono>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/localization/global_search.h"
#include "pipeline/localization/localizer.h"
#include "pipeline/recording/scan_read_ahead.h"

namespace lidarloc {
using nlohmann::json;

MethodRun localizeRecording(const Recording& recording, const PriorMap& map, const LocalizeOptions& options) {
  if (recording.size() == 0 || recording.info(0).scan_path.empty())
    throw InputError(recording.root(), "has no scans to localize (poses only)");
  Pose start = options.start.guess;
  if (options.start.kind == LocalizationStart::Kind::GroundTruth) {
    if (!recording.info(0).ground_truth)
      throw InputError(recording.root(),
                       "--init gt needs a ground-truth pose of the first frame, and it has none "
                       "(give a guess: --init X,Y,Z,YAW_DEG, or --init global)");
    start = *recording.info(0).ground_truth;
  }
  MapLocalizer localizer(map, options.params, options.odometry_params, options.odometry_limits);
  const std::size_t frames = options.max_frames ? std::min(options.max_frames, recording.size()) : recording.size();

  MethodRun run;
  run.method = "localize";
  double global_ms = 0;
  std::size_t places = 0;
  Progress progress("localizing", frames);
  ScanReadAhead scans(recording, frames);
  for (std::size_t i = 0; i < frames; ++i) {
    throwIfInterrupted();
    const Frame frame = scans.next();
    LocalizedFrame localized;
    if (i > 0) {
      localized = localizer.localize(frame.cloud, frame.info.timestamp);
    } else if (options.start.kind == LocalizationStart::Kind::Global) {
      const auto search_begin = std::chrono::steady_clock::now();
      const GlobalSearch search(map);
      std::vector<Pose> hypotheses;
      for (const GlobalSearch::Candidate& c : search.candidates(frame.cloud, kGlobalStartCandidates))
        hypotheses.push_back(c.pose);
      if (hypotheses.empty())
        throw InputError(frame.info.scan_path, "--init global: the scan shows no walls to search the map with");
      localized = localizer.start(frame.cloud, frame.info.timestamp, hypotheses);
      global_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - search_begin).count();
      places = search.places();
    } else {
      localized = localizer.localize(frame.cloud, frame.info.timestamp, start);
    }
    FrameRecord record;
    record.index = i;
    record.id = frame.info.id;
    record.timestamp = frame.info.timestamp;
    record.registration = localized.map_match;
    record.motion = localized.map_match.motion;
    record.flagged = !localized.flag.empty();
    record.reason = localized.flag;
    run.poses.push_back(localized.pose);
    run.frames.push_back(std::move(record));
    progress.advance();
  }
  progress.finish();
  run.parameters = localizer.parameters();
  run.parameters["map_memory_bytes"] = localizer.mapMemory();
  const MapLocalizer::StartReport& report = localizer.startReport();
  json start_json = {{"kind", startKindName(options.start.kind)},
                     {"hypotheses", report.hypotheses},
                     {"inlier_ratio", report.inlier_ratio},
                     {"runner_up_inlier_ratio", report.runner_up_inlier_ratio}};
  if (options.start.kind == LocalizationStart::Kind::Global)
    start_json.update({{"method", "range-profile place search + registration"}, {"places", places}, {"ms", global_ms}});
  run.parameters["start"] = start_json;
  return run;
}

}  // namespace lidarloc
