// lidarloc simulate --out DIR: a recording from the built-in urban LIDAR simulator,
// in the thesis/CARLA layout.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/simulation/simulation.h"

namespace lidarloc::app {
namespace {

struct SimulateOptions {
  std::string out, town = "downtown", preset = "hdl64", format = "ascii", intensity_model, route_kind = "random";
  std::vector<int> loop_blocks = {1, 1};
  std::uint64_t seed = 1, town_seed = 0, traffic_seed = 0;
  std::size_t frames = 0;
  double route_length = 0;
  int traffic = 0;
  std::vector<double> mount;
  bool list = false, no_sweep_motion = false, force = false, ideal = false;
  std::vector<double> parameter_values;
  std::vector<CLI::Option*> parameter_options;
  CLI::Option *frames_opt = nullptr, *route_opt = nullptr, *traffic_opt = nullptr, *town_seed_opt = nullptr,
              *traffic_seed_opt = nullptr;
};

void printLists() {
  std::printf("LIDAR presets (--lidar):\n");
  for (const std::string& name : sim::lidarPresetNames()) {
    const sim::LidarConfig c = sim::lidarPreset(name);
    std::printf(
        "  %-14s %4d channels, %5.0f m, %8.0f points/s, %4.0f Hz, fov %+.1f/%+.1f deg, mount z %.2f m "
        "(%zu rays/frame)\n",
        name.c_str(), c.channels, c.range, c.points_per_second, c.rotation_frequency, c.upper_fov, c.lower_fov,
        c.mount.z, c.raysPerFrame());
  }
  std::printf("towns (--town):\n");
  for (const std::string& name : sim::availableTowns()) std::printf("  %s\n", name.c_str());
}

sim::SimulationConfig configFrom(const SimulateOptions& o) {
  sim::SimulationConfig config;
  config.town = o.town;
  if (o.town_seed_opt->count()) config.town_seed = o.town_seed;
  config.seed = o.seed;
  if (o.traffic_seed_opt->count()) config.traffic_seed = o.traffic_seed;
  config.sweep_motion = !o.no_sweep_motion;
  config.ideal = o.ideal;
  if (o.frames_opt->count()) config.frames = o.frames;
  if (o.route_opt->count()) config.route_length = o.route_length;
  if (o.route_kind == "loop") {
    config.loop_columns = o.loop_blocks[0];
    config.loop_rows = o.loop_blocks[1];
  }
  if (o.traffic_opt->count()) config.traffic_cars = o.traffic;
  config.lidar = sim::lidarPreset(o.preset);
  const auto& parameters = sim::lidarParameters();
  for (std::size_t i = 0; i < parameters.size(); ++i)
    if (o.parameter_options[i]->count()) parameters[i].set(config.lidar, o.parameter_values[i]);
  if (!o.mount.empty()) config.lidar.mount = {o.mount[0], o.mount[1], o.mount[2], o.mount[3], o.mount[4], o.mount[5]};
  if (!o.intensity_model.empty())
    config.lidar.intensity_model = o.intensity_model == "carla"          ? sim::IntensityModel::Carla
                                   : o.intensity_model == "reflectivity" ? sim::IntensityModel::Reflectivity
                                                                         : sim::IntensityModel::Reflectance;
  config.format = o.format == "binary" ? PlyFormat::BinaryLittleEndian : PlyFormat::Ascii;
  return config;
}

}  // namespace

void registerSimulateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "simulate",
      "Simulate a LIDAR recording in a procedural town (thesis/CARLA layout: pointclouds/, actortransforms/, "
      "relative_transform.txt, recording.json)");
  auto o = std::make_shared<SimulateOptions>();
  cmd->add_option("--out", o->out, "Output recording folder (replaced only when lidarloc wrote it)");
  cmd->add_flag("--force", o->force, kForceHelp);
  cmd->add_option("--town", o->town, "Town name in assets/towns/ or path to a scene .json")->capture_default_str();
  o->town_seed_opt = cmd->add_option("--town-seed", o->town_seed, "Override the town file's layout_seed");
  cmd->add_option("--seed", o->seed, "Seed of route, traffic and sensor noise")->capture_default_str();
  o->traffic_seed_opt =
      cmd->add_option("--traffic-seed", o->traffic_seed,
                      "Seed of traffic and sensor noise only: the route of --seed driven again among other traffic");
  o->frames_opt =
      cmd->add_option("--frames", o->frames, "Frames to write (default 100, or until the end of --route-length)")
          ->check(CLI::Range(std::size_t{1}, std::size_t{100000}));
  o->route_opt =
      cmd->add_option("--route-length", o->route_length, "Ego route length in metres; the vehicle halts at its end")
          ->check(CLI::Range(10.0, 1e6));
  cmd->add_option("--route", o->route_kind,
                  "Ego route: random (turns at random), or loop (right turns around --loop-blocks blocks, lap after "
                  "lap, to revisit places)")
      ->check(CLI::IsMember({"random", "loop"}))
      ->capture_default_str();
  cmd->add_option("--loop-blocks", o->loop_blocks, "Blocks the loop goes around: columns rows")
      ->expected(2)
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  o->traffic_opt = cmd->add_option("--traffic", o->traffic, "Number of moving traffic cars (default: the town's)")
                       ->check(CLI::Range(0, 500));
  cmd->add_option("--lidar", o->preset,
                  "LIDAR preset: carla-default, thesis, hdl64, vlp16, livox-avia, os1-64, os1-64-gen1")
      ->capture_default_str();
  cmd->add_option("--format", o->format, "PLY format")
      ->check(CLI::IsMember({"ascii", "binary"}))
      ->capture_default_str();
  cmd->add_flag("--no-sweep-motion", o->no_sweep_motion,
                "Cast each frame from the sensor pose at its timestamp, as CARLA does (no motion distortion, no "
                "per-point times)");
  cmd->add_flag("--ideal", o->ideal,
                "The ideal world: no real-sensor models (beam layout, calibration error, footprint, detection) and "
                "a town without its surface models (relief, grass, vegetation volumes, windows, clutter)");
  cmd->add_flag("--list", o->list, "List the LIDAR presets and towns, then exit");

  auto* sensor = cmd->add_option_group("LIDAR parameters", "Override single parameters of the preset (CARLA names)");
  const auto& parameters = sim::lidarParameters();
  o->parameter_values.resize(parameters.size());
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    std::string names = std::string("--") + parameters[i].name;
    std::string dashed = parameters[i].name;
    for (char& ch : dashed)
      if (ch == '_') ch = '-';
    if (dashed != parameters[i].name) names += ",--" + dashed;
    o->parameter_options.push_back(sensor->add_option(names, o->parameter_values[i], parameters[i].help));
  }
  sensor
      ->add_option("--intensity_model,--intensity-model", o->intensity_model,
                   "carla: exp(-a d); reflectivity: exp(-a d) * reflectivity * |cos incidence|; reflectance: exp(-a "
                   "d) * reflectivity * (1 - w + w |cos incidence|)")
      ->check(CLI::IsMember({"carla", "reflectivity", "reflectance"}));
  sensor->add_option("--mount", o->mount, "Sensor on the vehicle: x y z roll pitch yaw (CARLA convention, degrees)")
      ->expected(6);

  cmd->callback([o] {
    if (o->list) return printLists();
    if (o->out.empty()) throw CLI::RequiredError("--out");
    const sim::SimulationConfig config = configFrom(*o);
    OutputPolicy policy{"simulate", {}, o->force};
    if (std::filesystem::exists(o->town)) policy.inputs.push_back(o->town);  // a scene file, not a town name
    const sim::SimulationSummary s = sim::simulate(config, o->out, policy);
    std::printf("wrote %s: %zu frames (%s, %s PLY), %.1f s simulated, %.0f m driven\n", o->out.c_str(), s.frames,
                config.lidar.preset.c_str(), o->format.c_str(), s.duration, s.driven_length);
    std::printf("points per frame: min %zu, mean %.0f, max %zu; %zu rays cast in %.1f s\n", s.points_min,
                static_cast<double>(s.points_total) / s.frames, s.points_max, s.rays_cast, s.wall_seconds);
  });
}

}  // namespace lidarloc::app
