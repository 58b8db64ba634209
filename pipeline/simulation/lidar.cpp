#include "pipeline/simulation/lidar.h"

#include <cmath>
#include <sstream>

#include "pipeline/common/error.h"

namespace lidarloc::sim {

const char* intensityModelName(IntensityModel model) {
  return model == IntensityModel::Carla ? "carla" : "reflectivity";
}

int LidarConfig::stepsPerFrame() const {
  // A small tolerance so that sensor_tick = 0.1 at fps = 10 is one step, not two.
  return std::max(1, static_cast<int>(std::ceil(sensor_tick * fps - 1e-6)));
}

int LidarConfig::raysPerChannel() const {
  return static_cast<int>(std::round(points_per_second / fps / channels));  // std::round: half away from zero
}

std::vector<double> LidarConfig::channelElevations() const {
  std::vector<double> elevations(channels);
  const double delta = channels == 1 ? 0.0 : (upper_fov - lower_fov) / (channels - 1);
  for (int i = 0; i < channels; ++i) elevations[i] = upper_fov - i * delta;
  return elevations;
}

const std::vector<std::string>& lidarPresetNames() {
  static const std::vector<std::string> names = {"carla-default", "thesis", "hdl64", "vlp16", "os1-64"};
  return names;
}

LidarConfig lidarPreset(const std::string& name) {
  LidarConfig c;
  c.preset = name;
  if (name == "carla-default") {
    // The blueprint defaults of sensor.lidar.ray_cast in CARLA 0.9.10 and later.
    c.channels = 32;
    c.range = 10;
    c.points_per_second = 56000;
    c.rotation_frequency = 10;
    c.upper_fov = 10;
    c.lower_fov = -30;
    c.horizontal_fov = 360;
    c.fps = 10;
    c.noise_stddev = 0;
    c.dropoff_general_rate = 0.45;
    c.dropoff_intensity_limit = 0.8;
    c.dropoff_zero_intensity = 0.4;
    c.atmosphere_attenuation_rate = 0.004;
    c.intensity_model = IntensityModel::Carla;
    c.mount = {0, 0, 2.4, 0, 0, 0};
  } else if (name == "thesis") {
    // The 2019 thesis' CARLA 0.9.5 sensor: no noise or dropoff existed then.
    c.channels = 360;
    c.range = 30;
    c.points_per_second = 1.3e6;
    c.rotation_frequency = 20;
    c.upper_fov = 45;
    c.lower_fov = -60;
    c.fps = 20;
    c.noise_stddev = 0;
    c.dropoff_general_rate = 0;
    c.dropoff_intensity_limit = 1;
    c.dropoff_zero_intensity = 0;
    c.mount = {0, 0, 4.0, 0, 0, 0};
  } else if (name == "hdl64") {
    // Velodyne HDL-64E as on the KITTI car: +2 to -24.8 degrees, ~1.3 M points/s.
    c.channels = 64;
    c.range = 120;
    c.points_per_second = 1.3e6;
    c.upper_fov = 2;
    c.lower_fov = -24.8;
    c.noise_stddev = 0.02;
    c.dropoff_intensity_limit = 0.02;
    c.dropoff_zero_intensity = 0.5;
    c.mount = {0, 0, 1.73, 0, 0, 0};
  } else if (name == "vlp16") {
    c.channels = 16;
    c.range = 100;
    c.points_per_second = 3.0e5;
    c.upper_fov = 15;
    c.lower_fov = -15;
    c.noise_stddev = 0.03;
    c.dropoff_intensity_limit = 0.02;
    c.dropoff_zero_intensity = 0.5;
    c.mount = {0, 0, 1.8, 0, 0, 0};
  } else if (name == "os1-64") {
    // Ouster OS1-64 in 1024x10 mode, 45 degree vertical field of view.
    c.channels = 64;
    c.range = 120;
    c.points_per_second = 64 * 1024 * 10;
    c.upper_fov = 22.5;
    c.lower_fov = -22.5;
    c.noise_stddev = 0.03;
    c.dropoff_intensity_limit = 0.02;
    c.dropoff_zero_intensity = 0.5;
    c.mount = {0, 0, 1.8, 0, 0, 0};
  } else {
    std::string known;
    for (const auto& n : lidarPresetNames()) known += (known.empty() ? "" : ", ") + n;
    throw Error("unknown LIDAR preset '" + name + "' (known: " + known + ")");
  }
  return c;
}

namespace {
[[noreturn]] void invalid(const std::string& name, double value, const std::string& allowed) {
  std::ostringstream msg;
  msg << "LIDAR parameter " << name << " = " << value << " is invalid: " << allowed;
  throw Error(msg.str());
}

void requireIn(const char* name, double value, double lo, double hi, bool lo_open = false) {
  if (!std::isfinite(value) || value > hi || value < lo || (lo_open && value == lo)) {
    std::ostringstream allowed;
    allowed << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
    invalid(name, value, allowed.str());
  }
}
}  // namespace

void validate(const LidarConfig& c) {
  requireIn("channels", c.channels, 1, 4096);
  requireIn("range", c.range, 0, 2000, true);
  requireIn("points_per_second", c.points_per_second, 0, 1e9, true);
  requireIn("rotation_frequency", c.rotation_frequency, 0, 1000, true);
  requireIn("upper_fov", c.upper_fov, -90, 90);
  requireIn("lower_fov", c.lower_fov, -90, 90);
  if (c.channels > 1 && !(c.lower_fov < c.upper_fov))
    invalid("lower_fov", c.lower_fov, "must be below upper_fov (" + std::to_string(c.upper_fov) + ")");
  requireIn("horizontal_fov", c.horizontal_fov, 0, 360, true);
  requireIn("fps", c.fps, 0, 1000, true);
  requireIn("sensor_tick", c.sensor_tick, 0, 3600);
  requireIn("noise_stddev", c.noise_stddev, 0, 10);
  requireIn("dropoff_general_rate", c.dropoff_general_rate, 0, 1);
  requireIn("dropoff_intensity_limit", c.dropoff_intensity_limit, 0, 1);
  requireIn("dropoff_zero_intensity", c.dropoff_zero_intensity, 0, 1);
  requireIn("atmosphere_attenuation_rate", c.atmosphere_attenuation_rate, 0, 10);
  for (double v : {c.mount.x, c.mount.y, c.mount.z, c.mount.roll, c.mount.pitch, c.mount.yaw})
    if (!std::isfinite(v)) throw Error("LIDAR mount has a non-finite value");
  if (c.raysPerChannel() < 1)
    invalid("points_per_second", c.points_per_second,
            "gives less than one ray per laser and step (points_per_second / fps / channels < 0.5)");
  if (c.raysPerFrame() > 50'000'000)
    invalid("points_per_second", c.points_per_second, "gives more than 50 million rays per frame");
}

const std::vector<LidarParameter>& lidarParameters() {
  auto number = [](const char* name, const char* help, double LidarConfig::*field) {
    return LidarParameter{name, help, [field](const LidarConfig& c) { return c.*field; },
                          [field](LidarConfig& c, double v) { c.*field = v; }};
  };
  static const std::vector<LidarParameter> parameters = {
      {"channels", "number of lasers", [](const LidarConfig& c) { return static_cast<double>(c.channels); },
       [](LidarConfig& c, double v) {
         if (v != std::floor(v) || v < 1 || v > 4096) invalid("channels", v, "must be a whole number in [1, 4096]");
         c.channels = static_cast<int>(v);
       }},
      number("range", "maximum distance, m", &LidarConfig::range),
      number("points_per_second", "rays cast per second by all lasers", &LidarConfig::points_per_second),
      number("rotation_frequency", "head rotation, Hz", &LidarConfig::rotation_frequency),
      number("upper_fov", "elevation of the top laser, degrees", &LidarConfig::upper_fov),
      number("lower_fov", "elevation of the bottom laser, degrees", &LidarConfig::lower_fov),
      number("horizontal_fov", "horizontal field of view, degrees", &LidarConfig::horizontal_fov),
      number("fps", "simulation steps per second (fixed step 1/fps)", &LidarConfig::fps),
      number("sensor_tick", "seconds between frames (0: every step)", &LidarConfig::sensor_tick),
      number("noise_stddev", "Gaussian range noise along the ray, m", &LidarConfig::noise_stddev),
      number("dropoff_general_rate", "share of rays dropped at random", &LidarConfig::dropoff_general_rate),
      number("dropoff_intensity_limit", "intensity above which no point is dropped",
             &LidarConfig::dropoff_intensity_limit),
      number("dropoff_zero_intensity", "drop probability of a point of zero intensity",
             &LidarConfig::dropoff_zero_intensity),
      number("atmosphere_attenuation_rate", "a in intensity = exp(-a d), 1/m",
             &LidarConfig::atmosphere_attenuation_rate),
  };
  return parameters;
}

}  // namespace lidarloc::sim
