// lidarloc map-eval MAP (--town T | --reference MAP) --out DIR: how accurate and how
// complete a map is, against the true surfaces of the simulated town or a reference
// map: metrics.json, metrics.md and two figures (lidarloc-full: it renders them).
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/figure_output.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/localization/map_accuracy.h"
#include "pipeline/localization/map_building.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/recording.h"
#include "pipeline/simulation/simulation.h"
#include "pipeline/simulation/town.h"
#include "plots/figure_set.h"
#include "plots/figures.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

struct MapEvalOptions {
  std::string map, town, reference, recording, out, size = "1600x1000";
  std::uint64_t town_seed = 0;
  CLI::Option* town_seed_opt = nullptr;
  MapAccuracyOptions accuracy;
  bool force = false;
};

// The recording a map was built from, as its map.json names it, when it is still there.
std::optional<fs::path> recordingOfMap(const PriorMap& map) {
  if (map.source.value("kind", "") != "recording" || !map.source.contains("recording")) return std::nullopt;
  const fs::path path = map.source["recording"].get<std::string>();
  if (!fs::is_directory(path)) return std::nullopt;
  return path;
}

// The sensor's elevation band and range, from a simulated recording's recording.json.
void sensorReachOf(const fs::path& recording, MapAccuracyOptions& options) {
  const fs::path file = recording / "recording.json";
  if (!fs::is_regular_file(file)) return;
  const nlohmann::json json = readJsonFile(file);
  if (!json.contains("lidar") || !json["lidar"].is_object()) return;
  const nlohmann::json& lidar = json["lidar"];
  constexpr double kMarginDeg = 1.0;  // beam divergence, mount and calibration error
  if (lidar.contains("upper_fov") && lidar["upper_fov"].is_number())
    options.upper_elevation_deg = lidar["upper_fov"].get<double>() + kMarginDeg;
  if (lidar.contains("lower_fov") && lidar["lower_fov"].is_number())
    options.lower_elevation_deg = lidar["lower_fov"].get<double>() - kMarginDeg;
  if (lidar.contains("range") && lidar["range"].is_number())
    options.view_range = std::min(options.view_range, lidar["range"].get<double>());
}

MapAccuracy evaluateInTown(const MapEvalOptions& o, const PriorMap& map, MapAccuracyOptions options) {
  const std::optional<fs::path> recording_dir =
      o.recording.empty() ? recordingOfMap(map) : std::optional<fs::path>(o.recording);
  const bool survey = !recording_dir && map.source.value("kind", "") == "survey";
  if (!recording_dir && !survey)
    throw InputError(map.folder / "map.json",
                     "names no recording that is still there and is no survey: give --recording, the drive whose "
                     "route the map's surfaces were seen from");
  // The town as it was: the recording's or the survey's layout seed, unless given.
  std::optional<sim::RecordedTown> recorded;
  if (recording_dir) recorded = sim::readRecordedTown(*recording_dir);
  std::optional<std::uint64_t> layout_seed;
  if (o.town_seed_opt->count())
    layout_seed = o.town_seed;
  else if (recorded)
    layout_seed = recorded->layout_seed;
  else if (survey && map.source.contains("layout_seed") && map.source["layout_seed"].is_number_unsigned())
    layout_seed = map.source["layout_seed"].get<std::uint64_t>();
  const sim::Town town = sim::loadTown(o.town, layout_seed);
  const std::string made_in = recorded ? recorded->name : survey ? map.source.value("town", "") : "";
  if (!made_in.empty() && made_in != town.name())
    throw InputError(recording_dir ? *recording_dir / "recording.json" : map.folder / "map.json",
                     "was made in the town '" + made_in + "', not in '" + town.name() + "'");

  std::vector<Eigen::Vector3f> viewpoints;
  std::optional<std::vector<sim::RecordedTrafficCar>> traffic;
  if (recording_dir) {
    const Recording recording = Recording::open(*recording_dir);
    if (!recording.hasGroundTruth())
      throw InputError(recording.root(), "has no ground-truth poses: no route to see the town's surfaces from");
    std::vector<Eigen::Vector3d> route;
    for (const FrameInfo& f : recording.frames())
      if (f.ground_truth) route.push_back(f.ground_truth->translation());
    constexpr double kViewpointSpacing = 2.0;  // [m] along the route
    viewpoints = viewpointsAlong(route, kViewpointSpacing);
    if (map.source.contains("max_range_m") && map.source["max_range_m"].is_number())
      options.view_range = map.source["max_range_m"].get<double>();
    sensorReachOf(*recording_dir, options);
    traffic = sim::readRecordedTraffic(*recording_dir);
  } else {
    viewpoints = surveyPositions(town);
    options.view_range = kSurveyRange;
    options.lower_elevation_deg = -kSurveyElevationDeg;
    options.upper_elevation_deg = kSurveyElevationDeg;
  }
  return mapAccuracyInTown(map, town, viewpoints, traffic ? &*traffic : nullptr, options);
}

void run(const MapEvalOptions& o) {
  if (o.town.empty() == o.reference.empty()) throw Error("give one of --town NAME and --reference MAP");
  if (!o.reference.empty() && (!o.recording.empty() || o.town_seed_opt->count() || o.accuracy.align))
    throw Error("--recording, --town-seed and --align go with --town, not with --reference");
  OutputPolicy policy{"map-eval", {o.map}, o.force};
  if (!o.reference.empty()) policy.inputs.push_back(o.reference);
  if (!o.recording.empty()) policy.inputs.push_back(o.recording);
  if (fs::exists(o.town)) policy.inputs.push_back(o.town);
  // The drive map.json names is read too (its route and traffic).
  const nlohmann::json source = readPriorMapInfo(o.map).value("source", nlohmann::json::object());
  if (o.reference.empty() && o.recording.empty() && source.value("kind", "") == "recording" &&
      source.contains("recording") && fs::is_directory(source["recording"].get<std::string>()))
    policy.inputs.push_back(source["recording"].get<std::string>());
  checkOutputTarget(o.out, policy);
  FigureCommandOptions figure_options;
  figure_options.size = o.size;
  const viz::ImageSize size = figure_options.imageSize();

  const PriorMap map = readPriorMap(o.map);
  const MapAccuracy accuracy = o.reference.empty()
                                   ? evaluateInTown(o, map, o.accuracy)
                                   : mapAccuracyAgainstReference(map, readPriorMap(o.reference), o.accuracy);

  AtomicDirectory out(o.out, policy);
  writeFileAtomically(out.path() / "metrics.json", dumpJson(mapAccuracyJson(accuracy, map)));
  writeFileAtomically(out.path() / "metrics.md", mapAccuracyMarkdown(accuracy, map));
  const plots::MapErrors errors = plots::mapErrorsOf(accuracy, map.cloud.points);
  const std::string subtitle = fs::path(o.map).filename().string() + " against the " + accuracy.against;
  std::vector<plots::FigureJob> jobs = {
      {"map_accuracy.png",
       "The map from above coloured by each point's distance to the true surface, and the "
       "distances' histogram.",
       [&] { return plots::mapAccuracyFigure(errors, subtitle); }}};
  if (!errors.worst_areas.empty())
    jobs.push_back({"worst_areas.png", "The worst areas of the map, close up.",
                    [&] { return plots::worstAreasFigure(errors, subtitle); }});
  fs::create_directories(out.path() / "figures");
  renderFigures(jobs, out.path() / "figures", size);
  out.commit();

  const DistanceStats& s = accuracy.static_points;
  std::printf("%s: %zu static points, median %.3f m, p95 %.3f m, max %.3f m; completeness %.1f %% within %.2f m\n",
              out.target().c_str(), s.count, s.median, s.p95, s.max, 100 * accuracy.completeness,
              accuracy.options.completeness_radius);
  if (accuracy.moving_known)
    std::printf("%zu points on traffic's paths (moving objects), counted apart\n", accuracy.moving_points.count);
}

}  // namespace

void registerMapEvalCommand(CLI::App& app) {
  static MapEvalOptions o;
  auto* cmd = app.add_subcommand("map-eval", kMapEvalDescription);
  cmd->add_option("MAP", o.map, "Map folder (map.pcd, map.json) of `lidarloc map`")->required();
  cmd->add_option("--town", o.town,
                  "The simulated town the map was made in (name in assets/towns/ or a scene .json): distances to its "
                  "true surfaces");
  o.town_seed_opt = cmd->add_option("--town-seed", o.town_seed,
                                    "The town's layout seed (default: the recording's or the survey's, else the "
                                    "town file's)");
  cmd->add_option("--reference", o.reference, "A reference map folder in the same frame, instead of --town");
  cmd->add_option("--recording", o.recording,
                  "With --town: the drive whose route the surfaces were seen from and whose traffic is told apart "
                  "(default: the recording map.json names)");
  cmd->add_option("-o,--out", o.out, "Folder to write: metrics.json, metrics.md, figures/")->required();
  cmd->add_flag("--force", o.force, kForceHelp);
  cmd->add_option("--radius", o.accuracy.completeness_radius,
                  "Completeness: a surface counts as mapped with a map point this near [m]")
      ->check(CLI::Range(0.01, 10.0))
      ->capture_default_str();
  cmd->add_option("--max-distance", o.accuracy.max_distance,
                  "Distances are looked for up to here [m]; farther points count as this far")
      ->check(CLI::Range(0.05, 100.0))
      ->capture_default_str();
  cmd->add_flag("--align", o.accuracy.align,
                "With --town: first move the map rigidly onto the town's surfaces, for a map in a frame of its own "
                "(made with slam's or the odometry's poses)");
  cmd->add_option("--size", o.size, "Figure size in pixels, WIDTHxHEIGHT")->capture_default_str();
  cmd->callback([] { run(o); });
}

}  // namespace lidarloc::app
