#include "plots/figure_set.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <fstream>
#include <limits>
#include <memory>
#include <unordered_map>

#include "pipeline/common/error.h"
#include "pipeline/localization/map_accuracy.h"
#include "pipeline/localization/map_building.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/registration/odometry/rigid_motion.h"
#include "pipeline/simulation/simulation.h"
#include "pipeline/simulation/town.h"
#include "plots/figures.h"

namespace lidarloc::plots {
namespace fs = std::filesystem;
namespace {

std::string recordingName(const evaluation::GroundTruth& gt) {
  const fs::path p = fs::absolute(gt.trajectory.source).lexically_normal();
  return p.has_filename() ? p.filename().string() : p.parent_path().filename().string();
}

// Times of a sequence, or its frame numbers when it has none.
void setTimes(PoseSeries& t, const std::vector<double>& timestamps, const std::vector<std::int64_t>& ids,
              std::size_t size) {
  if (timestamps.size() == size) {
    t.times = timestamps;
    return;
  }
  t.time_label = "frame";
  for (std::size_t i = 0; i < size; ++i) t.times.push_back(ids.size() == size ? double(ids[i]) : double(i));
}

PoseSeries referenceOf(const evaluation::GroundTruth& gt) {
  PoseSeries t;
  t.name = "reference";
  t.poses = gt.trajectory.poses;
  setTimes(t, gt.trajectory.timestamps, gt.trajectory.ids, t.poses.size());
  return t;
}

// The estimate as the metrics saw it: associated poses, aligned to the reference; its
// loop closures between associated frames.
PoseSeries alignedEstimateOf(const evaluation::MethodEvaluation& m) {
  PoseSeries t;
  t.name = m.method;
  t.poses = m.aligned_estimate;
  setTimes(t, m.matched.timestamps, m.matched.ids, t.poses.size());
  if (m.run && !m.run->loop_closures.empty() && m.matched.ids.size() == t.poses.size()) {
    std::unordered_map<std::int64_t, std::size_t> index;
    for (std::size_t i = 0; i < m.matched.ids.size(); ++i) index.emplace(m.matched.ids[i], i);
    for (const auto& [query, match] : m.run->loop_closures) {
      const auto q = index.find(query), r = index.find(match);
      if (q != index.end() && r != index.end()) t.loops.emplace_back(q->second, r->second);
    }
  }
  return t;
}

MethodErrors errorsOf(const evaluation::MethodEvaluation& m) {
  MethodErrors e;
  e.method = m.method;
  PoseSeries timing;
  setTimes(timing, m.matched.timestamps, m.matched.ids, m.matched.size());
  e.times = timing.times;
  e.time_label = timing.time_label;
  for (std::size_t i = 0; i < m.thesis.errors.size(); ++i) {
    const auto& a = m.thesis.errors[i];
    e.translation.emplace_back(a[evaluation::kAxisX], a[evaluation::kAxisY], a[evaluation::kAxisZ]);
    e.rotation.emplace_back(a[evaluation::kAxisRoll], a[evaluation::kAxisPitch], a[evaluation::kAxisYaw]);
  }
  e.ate = m.ate.translation_errors;
  for (const Pose& p : m.aligned_estimate) e.positions.push_back(p.translation());
  for (std::size_t i = 0; i < m.aligned_estimate.size() && i < m.matched.ground_truth.size(); ++i) {
    const Pose& truth = m.matched.ground_truth[i];
    e.vehicle_translation.push_back(truth.linear().transpose() *
                                    (m.aligned_estimate[i].translation() - truth.translation()));
  }
  return e;
}

std::string alignmentNote(const evaluation::Evaluation& e) {
  return std::string("estimates aligned: ") + evaluation::alignmentModeName(e.options.alignment);
}

std::string subtitleOf(const evaluation::Evaluation& e) {
  return recordingName(e.ground_truth) + " \u00b7 " + std::to_string(e.ground_truth.trajectory.size()) +
         " frames \u00b7 " + alignmentNote(e);
}

MethodColors colorsOf(const evaluation::Evaluation& e) {
  std::vector<std::string> names;
  for (const auto& m : e.methods) names.push_back(m.method);
  return MethodColors(names);
}

std::string metres(double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g m", value);
  return buf;
}

// File-system safe method name for figure files.
std::string fileSafe(const std::string& name) {
  std::string out;
  for (char c : name) out += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return out;
}

// Scans read once for all map and alignment figures, cut to the map range.
class ScanCache {
 public:
  ScanCache(const Recording& recording, double range) : recording_(recording), range_(range) {}
  const PointCloud& scan(std::size_t frame) {
    auto it = scans_.find(frame);
    if (it != scans_.end()) return it->second;
    PointCloud cloud = recording_.load(frame).cloud;
    PointCloud kept;
    const float range2 = static_cast<float>(range_ * range_);
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (cloud.points[i].squaredNorm() <= range2) {
        kept.points.push_back(cloud.points[i]);
        kept.intensity.push_back(cloud.intensity[i]);
        if (cloud.hasTime()) kept.time.push_back(cloud.time[i]);
      }
    return scans_.emplace(frame, std::move(kept)).first->second;
  }

 private:
  const Recording& recording_;
  double range_;
  std::map<std::size_t, PointCloud> scans_;
};

// The associated pose i of a method whose source frame k has k + 1 associated too.
std::optional<std::size_t> pairIndex(const evaluation::MethodEvaluation& m, std::optional<std::size_t> frame) {
  const auto& gt_index = m.association.ground_truth_index;
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i + 1 < gt_index.size(); ++i) {
    if (gt_index[i + 1] != gt_index[i] + 1) continue;
    if (frame) {
      if (gt_index[i] == *frame) return i;
      continue;
    }
    const auto mid = gt_index.size() / 2;
    if (!best || (i > mid ? i - mid : mid - i) < (*best > mid ? *best - mid : mid - *best)) best = i;
  }
  return best;
}

// The town of a recording made by `lidarloc simulate`: its recording.json names the town
// (file and layout seed) that the simulator can build again. None when the scene file
// is gone.
std::optional<sim::RecordedTown> recordedTownOf(const evaluation::GroundTruth& gt) {
  if (!gt.from_recording) return std::nullopt;
  std::optional<sim::RecordedTown> recorded = sim::readRecordedTown(gt.trajectory.source);
  if (!recorded || !fs::exists(sim::townSceneFile(recorded->town))) return std::nullopt;
  return recorded;
}

// A town file edited since the recording no longer shows the recorded world.
std::string changedTownNote(const sim::RecordedTown& recorded, const sim::Town& town) {
  return !recorded.source_hash.empty() && recorded.source_hash != sim::townSourceHash(town)
             ? " \u00b7 warning: the town file changed since this recording was made"
             : "";
}

// Figure 11: the recording's town from above with the route.
std::optional<FigureJob> townFigureJob(const evaluation::GroundTruth& gt, std::shared_ptr<PoseSeries> reference) {
  const std::optional<sim::RecordedTown> recorded = recordedTownOf(gt);
  if (!recorded) return std::nullopt;
  const std::string subtitle =
      recordingName(gt) + " \u00b7 route of " + std::to_string(gt.trajectory.size()) + " frames";
  return FigureJob{
      "11_town.png",
      "The simulated town " + recorded->name + " from above with the route driven (black), start and end marked.",
      [recorded = *recorded, subtitle, reference] {
        const sim::Town t = sim::loadTown(recorded.town, recorded.layout_seed, recorded.ideal);
        ColoredMesh mesh;
        mesh.vertices = t.mesh().vertices;
        for (const auto& tri : t.mesh().triangles)
          mesh.triangles.emplace_back(static_cast<int>(tri[0]), static_cast<int>(tri[1]), static_cast<int>(tri[2]));
        for (const auto& c : t.mesh().colour)
          mesh.triangle_colors.push_back({c[0] / 255.f, c[1] / 255.f, c[2] / 255.f});
        std::vector<Eigen::Vector3d> route;
        for (const Pose& p : reference->poses) route.push_back(p.translation());
        return townFigure(mesh, route, recorded.name, subtitle + changedTownNote(recorded, t));
      }};
}

// Figure 13 for a `lidarloc localize` run whose map folder is still where run.json says.
std::optional<FigureJob> priorMapFigureJob(const evaluation::MethodEvaluation& m, const MethodColors& colors,
                                           const std::string& subtitle) {
  if (!m.run || !m.run->prior_map || !isPriorMapFolder(*m.run->prior_map) || m.matched.size() < 2) return std::nullopt;
  const fs::path map_folder = *m.run->prior_map;
  return FigureJob{"13_prior_map_" + fileSafe(m.method) + ".png",
                   "The prior map " + map_folder.filename().string() +
                       " from above (highest point per cell, coloured by height) "
                       "with " +
                       m.method +
                       "'s path as estimated in the map frame (not aligned), the reference beneath it, and "
                       "the frames it flagged.",
                   [&m, map_folder, colors, subtitle] {
                     const PriorMap map = readPriorMap(map_folder);
                     PoseSeries reference, estimate;
                     reference.name = "reference";
                     reference.poses = m.matched.ground_truth;
                     estimate.name = m.method;
                     estimate.poses = m.matched.estimate;
                     setTimes(estimate, m.matched.timestamps, m.matched.ids, estimate.poses.size());
                     std::vector<Eigen::Vector3d> flagged;
                     const auto& flagged_ids = m.run->flagged_ids;
                     for (std::size_t i = 0; i < m.matched.size(); ++i)
                       if (std::find(flagged_ids.begin(), flagged_ids.end(), m.matched.ids[i]) != flagged_ids.end())
                         flagged.push_back(m.matched.estimate[i].translation());
                     Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
                     for (const Pose& p : m.matched.estimate) {
                       lo = lo.cwiseMin(p.translation().head<2>());
                       hi = hi.cwiseMax(p.translation().head<2>());
                     }
                     lo.array() -= kPriorMapMargin, hi.array() += kPriorMapMargin;
                     // Cells no finer than the map, and few enough for any region.
                     const double cell = std::max(map.resolution, std::sqrt((hi - lo).prod() / kTopSurfaceMaxCells));
                     return priorMapFigure(topSurface(map.cloud, cell, lo, hi), cell, reference, estimate, flagged,
                                           colors, subtitle);
                   }};
}

// The associated poses whose scans make a method's maps: map_scans of them, evenly
// spaced over the run.
std::vector<std::size_t> mapSample(const evaluation::MethodEvaluation& m, std::size_t map_scans) {
  const std::size_t n = m.matched.size(), count = std::min(map_scans, n);
  std::vector<std::size_t> sample;
  for (std::size_t k = 0; k < count; ++k) sample.push_back(count > 1 ? k * (n - 1) / (count - 1) : 0);
  return sample;
}

// The same scans of a method placed by the reference poses and by its aligned poses,
// each timed scan deskewed with the velocity of the poses that place it (as `lidarloc
// map` does).
struct MethodMaps {
  std::vector<Eigen::Vector3f> reference, estimate;
};
MethodMaps methodMaps(const evaluation::MethodEvaluation& m, const Recording& recording, ScanCache& cache,
                      const FigureSetOptions& options) {
  const std::vector<std::size_t>& frame_of = m.association.ground_truth_index;
  std::vector<std::optional<Pose>> reference_at(recording.size()), estimate_at(recording.size());
  for (std::size_t i = 0; i < m.matched.size(); ++i) {
    reference_at[frame_of[i]] = m.matched.ground_truth[i];
    estimate_at[frame_of[i]] = m.aligned_estimate[i];
  }
  odometry::SweepDeskewer deskewer;
  auto placed = [&](const std::vector<std::optional<Pose>>& poses_at) {
    std::vector<PointCloud> scans;
    std::vector<Pose> poses;
    for (const std::size_t i : mapSample(m, options.map_scans)) {
      const std::size_t frame = frame_of[i];
      PointCloud scan = cache.scan(frame);
      if (scan.hasTime())
        if (const auto velocity = velocityAt(recording, poses_at, frame)) {
          std::vector<Eigen::Vector3f> deskewed;
          deskewer.deskew(scan.points, scan.time, *velocity, deskewed);
          scan.points = std::move(deskewed);
        }
      scans.push_back(std::move(scan));
      poses.push_back(*poses_at[frame]);
    }
    std::vector<const PointCloud*> pointers;
    for (const PointCloud& scan : scans) pointers.push_back(&scan);
    return accumulateMap(pointers, poses, options.map_voxel, options.map_range);
  };
  return {placed(reference_at), placed(estimate_at)};
}

// A simulated recording's town and traffic, loaded once for every method's figure 14.
class RecordedWorld {
 public:
  RecordedWorld(sim::RecordedTown recorded, fs::path recording)
      : recorded_(std::move(recorded)), recording_(std::move(recording)) {}
  const sim::RecordedTown& recorded() const { return recorded_; }
  const sim::Town& town() {
    if (!town_)
      town_ = std::make_unique<sim::Town>(sim::loadTown(recorded_.town, recorded_.layout_seed, recorded_.ideal));
    return *town_;
  }
  const std::vector<sim::RecordedTrafficCar>* traffic() {
    if (!traffic_read_) traffic_ = sim::readRecordedTraffic(recording_), traffic_read_ = true;
    return traffic_ ? &*traffic_ : nullptr;
  }

 private:
  sim::RecordedTown recorded_;
  fs::path recording_;
  std::unique_ptr<sim::Town> town_;
  std::optional<std::vector<sim::RecordedTrafficCar>> traffic_;
  bool traffic_read_ = false;
};

std::string centimetres(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f cm", 100 * metres);
  return buf;
}

// Figure 7: the KITTI drift of the methods that have it.
std::optional<FigureJob> driftFigureJob(const evaluation::Evaluation& e, const MethodColors& colors,
                                        const std::string& subtitle) {
  std::vector<DriftCurve> drift;
  for (const auto& m : e.methods) {
    if (!m.drift.available()) continue;
    DriftCurve c;
    c.method = m.method;
    for (const auto& l : m.drift.per_length) {
      c.lengths.push_back(l.length);
      c.translation_percent.push_back(l.translation_percent);
      c.rotation_deg_per_100m.push_back(l.rotation_deg_per_100m);
    }
    drift.push_back(std::move(c));
  }
  if (drift.empty()) return std::nullopt;
  return FigureJob{"07_drift.png",
                   "KITTI odometry drift: mean translation and rotation error of segments of each length "
                   "(unaligned estimates, a segment starting every " +
                       std::to_string(e.options.drift.step) + "th frame).",
                   [drift, colors, subtitle] { return driftFigure(drift, colors, subtitle); }};
}

// Figure 9: a scan pair of the method before and after its alignment (the pair
// options.pair_frame names, else the one in the middle).
std::optional<FigureJob> alignmentFigureJob(const evaluation::MethodEvaluation& m, const Recording& recording,
                                            std::shared_ptr<ScanCache> cache, const FigureSetOptions& options) {
  const auto i = pairIndex(m, options.pair_frame);
  if (!i) {
    if (options.pair_frame)
      throw Error("frame " + std::to_string(*options.pair_frame) + " and the next are not both estimated by " +
                  m.method);
    return std::nullopt;
  }
  const std::size_t source_frame = m.association.ground_truth_index[*i];
  return FigureJob{"09_alignment_" + fileSafe(m.method) + ".png",
                   "Scans " + std::to_string(recording.info(source_frame).id) + " (source) and " +
                       std::to_string(recording.info(source_frame + 1).id) +
                       " (target) seen from above, before alignment and after " + m.method + "'s estimate.",
                   [&m, i = *i, source_frame, cache, &recording, options] {
                     // T maps source points into the target frame: inv(E_{k+1}) E_k.
                     const Pose source_to_target = m.matched.estimate[i + 1].inverse() * m.matched.estimate[i];
                     char subtitle[160];
                     std::snprintf(subtitle, sizeof subtitle, "frames %lld -> %lld",
                                   static_cast<long long>(recording.info(source_frame).id),
                                   static_cast<long long>(recording.info(source_frame + 1).id));
                     return alignmentFigure(cache->scan(source_frame + 1), cache->scan(source_frame), source_to_target,
                                            m.method, subtitle, options.alignment_crop);
                   }};
}

// Figure 10: the method's scans placed by the reference poses and by its own.
FigureJob mapFigureJob(const evaluation::MethodEvaluation& m, const evaluation::Evaluation& e,
                       const Recording& recording, std::shared_ptr<PoseSeries> reference, const MethodColors& colors,
                       std::shared_ptr<ScanCache> cache, const FigureSetOptions& options) {
  return {"10_map_" + fileSafe(m.method) + ".png",
          "Maps accumulated from " + std::to_string(std::min(options.map_scans, m.matched.size())) +
              " scans placed by the reference poses (left) and by " + m.method +
              "'s aligned poses (right), one point per " + metres(options.map_voxel) + " voxel, coloured by height.",
          [&m, &e, &recording, reference, colors, cache, options] {
            const MethodMaps maps = methodMaps(m, recording, *cache, options);
            PoseSeries matched_reference;
            matched_reference.name = reference->name;
            matched_reference.poses = m.matched.ground_truth;
            matched_reference.times.assign(m.matched.size(), 0.0);
            return mapFigure(maps.reference, maps.estimate, matched_reference, alignedEstimateOf(m), colors,
                             subtitleOf(e));
          }};
}

// Figure 14: a method's map coloured by its distance to the town's true surfaces, the
// same scans placed by the reference poses for comparison in the subtitle.
FigureJob mapAccuracyFigureJob(const evaluation::MethodEvaluation& m, const Recording& recording,
                               const std::string& name, std::shared_ptr<ScanCache> cache,
                               std::shared_ptr<RecordedWorld> world, const FigureSetOptions& options) {
  return {"14_map_accuracy_" + fileSafe(m.method) + ".png",
          "The map of " + std::to_string(mapSample(m, options.map_scans).size()) + " scans placed by " + m.method +
              "'s aligned poses from above, each point coloured by its distance to the true surfaces of the "
              "simulated town " +
              world->recorded().name +
              " (the largest per cell; points on traffic's paths in magenta), the worst areas outlined, and the "
              "distances' histogram. The subtitle compares the same scans placed by the reference poses.",
          [&m, &recording, name, cache, world, options] {
            const MethodMaps maps = methodMaps(m, recording, *cache, options);
            const MapAccuracyOptions accuracy_options;
            const MapAccuracy estimate =
                pointAccuracyInTown(maps.estimate, world->town(), world->traffic(), accuracy_options);
            const MapAccuracy reference =
                pointAccuracyInTown(maps.reference, world->town(), world->traffic(), accuracy_options);
            const std::string subtitle =
                name + " \u00b7 " + m.method + ": median " + centimetres(estimate.static_points.median) + ", p95 " +
                centimetres(estimate.static_points.p95) + " \u00b7 reference poses: median " +
                centimetres(reference.static_points.median) + ", p95 " + centimetres(reference.static_points.p95) +
                changedTownNote(world->recorded(), world->town());
            return mapAccuracyFigure(mapErrorsOf(estimate, maps.estimate), subtitle);
          }};
}

}  // namespace

MapErrors mapErrorsOf(const MapAccuracy& accuracy, std::vector<Eigen::Vector3f> points) {
  MapErrors errors;
  errors.points = std::move(points);
  if (accuracy.alignment)
    for (Eigen::Vector3f& p : errors.points) p = accuracy.alignment->cast<float>() * p;
  errors.distance = accuracy.distance;
  errors.moving = accuracy.moving;
  errors.radius = accuracy.options.completeness_radius;
  // Most static points fall on the scale, and the radius sits well inside it.
  errors.scale_max = std::max({accuracy.static_points.p95, 3 * errors.radius, 0.01});
  for (const WorstArea& w : accuracy.worst_areas) errors.worst_areas.emplace_back(w.min, w.max);
  return errors;
}

std::vector<double> driftLengthsFor(double path_length) {
  if (path_length >= 800) return evaluation::kittiSegmentLengths();
  // Eight lengths of a round step, the longest at most the path.
  const double raw = std::max(path_length, 1.0) / 8;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  const double step = (f < 2 ? 1 : f < 5 ? 2 : 5) * magnitude;
  std::vector<double> lengths;
  for (int k = 1; k <= 8; ++k) lengths.push_back(k * step);
  return lengths;
}

std::vector<FigureJob> referenceFigureJobs(const evaluation::GroundTruth& gt) {
  if (gt.trajectory.poses.size() < 2) throw Error("the ground truth has fewer than two poses to plot");
  const auto reference = std::make_shared<PoseSeries>(referenceOf(gt));
  const std::string subtitle =
      recordingName(gt) + " \u00b7 " + std::to_string(gt.trajectory.size()) + " frames \u00b7 reference only";
  const MethodColors colors({});
  auto job = [&](std::string file, std::string caption, auto make) {
    return FigureJob{std::move(file), std::move(caption), [reference, subtitle, colors, make] {
                       return make(*reference, std::vector<PoseSeries>{}, colors, subtitle);
                     }};
  };
  std::vector<FigureJob> jobs = {
      job("01_path.png", "The reference path in the x-y and x-z planes.", pathFigure),
      job("02_position.png", "Reference position x, y, z over time.", positionFigure),
      job("03_orientation.png", "Reference roll, pitch and yaw over time.", orientationFigure),
      job("04_quaternion.png", "Reference orientation quaternion w, x, y, z over time.", quaternionFigure)};
  if (auto town = townFigureJob(gt, reference)) jobs.push_back(std::move(*town));
  return jobs;
}

std::vector<FigureJob> evaluationFigureJobs(const evaluation::Evaluation& e, const Recording* recording,
                                            const FigureSetOptions& options) {
  if (e.methods.empty()) throw Error("no evaluated methods to plot");
  const auto reference = std::make_shared<PoseSeries>(referenceOf(e.ground_truth));
  const std::string subtitle = subtitleOf(e);
  const MethodColors colors = colorsOf(e);
  auto estimates = std::make_shared<std::vector<PoseSeries>>();
  for (const auto& m : e.methods) estimates->push_back(alignedEstimateOf(m));

  std::vector<FigureJob> jobs;
  auto trajectoryJob = [&](std::string file, std::string caption, auto make) {
    jobs.push_back({std::move(file), std::move(caption), [reference, estimates, colors, subtitle, make] {
                      return make(*reference, *estimates, colors, subtitle);
                    }});
  };
  const std::string aligned = " Estimates " + alignmentNote(e).substr(std::string("estimates ").size()) + ".";
  trajectoryJob("01_path.png", "Path of the reference and each estimate in the x-y and x-z planes." + aligned,
                pathFigure);
  trajectoryJob("02_position.png", "Position x, y, z over time." + aligned, positionFigure);
  trajectoryJob("03_orientation.png", "Roll, pitch and yaw over time (yaw unwrapped)." + aligned, orientationFigure);
  trajectoryJob("04_quaternion.png", "Orientation quaternion w, x, y, z over time." + aligned, quaternionFigure);

  jobs.push_back({"05_axis_error.png",
                  "Per-axis error (estimate - reference) over time, angles wrapped to (-180, 180] deg." + aligned,
                  [&e, colors, subtitle] {
                    std::vector<MethodErrors> errors;
                    for (const auto& m : e.methods) errors.push_back(errorsOf(m));
                    return axisErrorFigure(errors, colors, subtitle);
                  }});
  jobs.push_back({"12_vehicle_error.png",
                  "Translation error, its longitudinal and lateral parts in the reference sensor frame, and yaw "
                  "error over time." +
                      aligned,
                  [&e, colors, subtitle] {
                    std::vector<MethodErrors> errors;
                    for (const auto& m : e.methods) errors.push_back(errorsOf(m));
                    return vehicleErrorFigure(errors, colors, subtitle);
                  }});
  jobs.push_back(
      {"06_ate.png",
       "Each estimated path coloured by its absolute translation error (ATE), each on its own scale." + aligned,
       [&e, reference, colors, subtitle] {
         std::vector<MethodErrors> errors;
         for (const auto& m : e.methods) errors.push_back(errorsOf(m));
         return ateFigure(*reference, errors, colors, subtitle);
       }});
  if (auto job = driftFigureJob(e, colors, subtitle)) jobs.push_back(std::move(*job));
  std::vector<MethodSummary> summaries;
  for (const auto& m : e.methods)
    summaries.push_back({m.method, m.ate.translation.rmse, m.run ? m.run->hz : std::nullopt});
  jobs.push_back(
      {"08_comparison.png",
       "ATE RMSE and processing rate (frames per second, from run.json; n/a where unknown) per method." + aligned,
       [summaries, colors, subtitle] { return comparisonFigure(summaries, colors, subtitle); }});

  for (const auto& m : e.methods)
    if (auto job = priorMapFigureJob(m, colors, subtitle)) jobs.push_back(std::move(*job));

  const bool has_scans = recording && recording->size() > 0 && !recording->info(0).scan_path.empty();
  if (!has_scans) {
    if (auto town = townFigureJob(e.ground_truth, reference)) jobs.push_back(std::move(*town));
    return jobs;
  }
  const auto cache = std::make_shared<ScanCache>(*recording, options.map_range);
  // Per method: first every scan-alignment figure, then every map.
  for (const auto& m : e.methods)
    if (auto job = alignmentFigureJob(m, *recording, cache, options)) jobs.push_back(std::move(*job));
  for (const auto& m : e.methods) jobs.push_back(mapFigureJob(m, e, *recording, reference, colors, cache, options));
  if (const std::optional<sim::RecordedTown> recorded = recordedTownOf(e.ground_truth)) {
    const auto world = std::make_shared<RecordedWorld>(*recorded, e.ground_truth.trajectory.source);
    for (const auto& m : e.methods)
      jobs.push_back(mapAccuracyFigureJob(m, *recording, recordingName(e.ground_truth), cache, world, options));
  }
  if (auto town = townFigureJob(e.ground_truth, reference)) jobs.push_back(std::move(*town));
  return jobs;
}

}  // namespace lidarloc::plots
