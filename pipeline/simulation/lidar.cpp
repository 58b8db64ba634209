#include "pipeline/simulation/lidar.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/common/error.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/simulation/random.h"

namespace lidarloc::sim {

const char* intensityModelName(IntensityModel model) {
  switch (model) {
    case IntensityModel::Carla:
      return "carla";
    case IntensityModel::Reflectivity:
      return "reflectivity";
    case IntensityModel::Reflectance:
      return "reflectance";
  }
  return "reflectivity";
}

int LidarConfig::stepsPerFrame() const {
  // A small tolerance so that sensor_tick = 0.1 at fps = 10 is one step, not two.
  return std::max(1, static_cast<int>(std::ceil(sensor_tick * fps - 1e-6)));
}

int LidarConfig::raysPerChannel() const {
  return static_cast<int>(std::round(points_per_second / fps / channels));  // std::round: half away from zero
}

namespace {
void appendEvenly(std::vector<double>& elevations, int count, double top, double bottom) {
  const double delta = count == 1 ? 0.0 : (top - bottom) / (count - 1);
  for (int i = 0; i < count; ++i) elevations.push_back(top - i * delta);
}
}  // namespace

std::vector<double> LidarConfig::channelElevations() const {
  std::vector<double> elevations;
  elevations.reserve(channels);
  if (lower_block_channels > 0) {
    appendEvenly(elevations, channels - lower_block_channels, upper_fov, upper_block_bottom);
    appendEvenly(elevations, lower_block_channels, lower_block_top, lower_fov);
  } else {
    appendEvenly(elevations, channels, upper_fov, lower_fov);
  }
  return elevations;
}

std::pair<double, double> LidarConfig::rosetteDirection(int channel, double t) const {
  const double turn = 2 * M_PI * channel / channels;
  const double a = 2 * M_PI * rosette_prism_rate * t + turn, b = -2 * M_PI * rosette_counter_rate * t + turn;
  // The sum of the two prisms' deflections, each half the field: within the unit disc.
  const double u = 0.5 * (std::cos(a) + std::cos(b)), v = 0.5 * (std::sin(a) + std::sin(b));
  return {0.5 * horizontal_fov * u, 0.5 * (upper_fov + lower_fov) + 0.5 * (upper_fov - lower_fov) * v};
}

double LidarConfig::raySpacing() const {
  if (!rosette()) return horizontal_fov * kRadiansPerDegree / raysPerChannel();
  // Each prism moves the beam at its rate times half the (mean) half field; the two
  // motions add at right angles on average.
  const double half_field = 0.25 * (horizontal_fov + upper_fov - lower_fov) * kRadiansPerDegree;
  const double speed = 0.5 * half_field * 2 * M_PI * std::hypot(rosette_prism_rate, rosette_counter_rate);
  return speed * stepSeconds() / raysPerChannel();
}

std::vector<double> LidarConfig::channelEmitterHeights() const {
  std::vector<double> heights(channels, emitter_height);
  if (lower_block_channels > 0)
    std::fill(heights.end() - lower_block_channels, heights.end(), lower_block_emitter_height);
  return heights;
}

std::vector<LaserCalibrationError> laserCalibrationErrors(const LidarConfig& c) {
  // Its own stream: the same sensor whatever the route, traffic or noise seeds.
  Rng rng(static_cast<std::uint64_t>(c.calibration_seed), 0x63616c);
  std::vector<LaserCalibrationError> errors(c.channels);
  for (LaserCalibrationError& e : errors) {
    const double a = standardNormal(rng.uniform(), rng.uniform()), b = standardNormal(rng.uniform(), rng.uniform()),
                 r = standardNormal(rng.uniform(), rng.uniform());
    e = {c.calibration_elevation_stddev * a, c.calibration_azimuth_stddev * b, c.calibration_range_stddev * r};
  }
  return errors;
}

double incidenceTerm(const LidarConfig& config, double cos_incidence) {
  const double c = std::abs(cos_incidence);
  if (config.intensity_model != IntensityModel::Reflectance) return c;
  return 1 - config.intensity_incidence_weight + config.intensity_incidence_weight * c;
}

LidarConfig idealSensor(LidarConfig c) {
  c.lower_block_channels = 0;
  c.emitter_height = c.lower_block_emitter_height = 0;
  c.calibration_elevation_stddev = c.calibration_azimuth_stddev = c.calibration_range_stddev = 0;
  c.beam_divergence = 0;
  c.mixed_pixel_max_gap = 0;
  c.detection_range = 0;
  c.vehicle_body_length = c.vehicle_body_width = c.vehicle_body_height = 0;
  if (c.intensity_model == IntensityModel::Reflectance) c.intensity_model = IntensityModel::Reflectivity;
  return c;
}

namespace {
// What the real-sensor presets share: CARLA's dropoff replaced by detection by
// received power, the reflectance intensity model.
void realSensor(LidarConfig& c, double detection_range, double divergence_mrad) {
  c.intensity_model = IntensityModel::Reflectance;
  c.dropoff_intensity_limit = 1;
  c.dropoff_zero_intensity = 0;
  c.detection_range = detection_range;
  c.beam_divergence = divergence_mrad;
  c.mixed_pixel_max_gap = 1.5;  // about half a 10 ns pulse: closer surfaces merge into one return
  // KITTI's VW Passat estate, 4.8 m long: its sweeps lose the sectors of the boot and
  // the bonnet from -19 degrees down, +-20 and +-10 degrees wide in the lowest rings.
  // Bonnet and boot fall away to the sides: 0.8 m is the width of their crest.
  c.vehicle_body_length = 4.8;
  c.vehicle_body_width = 0.8;
  c.vehicle_body_height = 0.9;
}

void carlaDefault(LidarConfig& c) {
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
}

void thesisSensor(LidarConfig& c) {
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
}

void velodyneHdl64(LidarConfig& c) {
  // Velodyne HDL-64E S2 as on the KITTI car, ~1.3 M points/s: an upper block of 32
  // lasers 1/3 degree apart from +2 to -8.33 degrees, a lower block of 32 about 1/2
  // degree apart from -8.83 to -24.8. Data sheet: range accuracy < 2 cm, 50 m range
  // on pavement (10 %), ~2 mrad beams. Calibration residuals as Glennie and Lichti
  // (2010) found after the factory calibration: about 0.06 degree and 1.5 cm a laser;
  // the data sheet's 2 cm is the total, so 1.3 cm is left to each shot's noise.
  // The blocks fire from above the sensor's origin: an S2.1 factory calibration
  // (db.xml, vert_offset_correction) puts the upper block's lasers 0.19-0.21 m up,
  // the lower block's 0.105-0.122 m. KITTI's sweeps show it: no point lies below -24
  // degrees seen from the origin, and the lower block's top laser lands on the ground
  // above -8.5 degrees.
  c.channels = 64;
  c.range = 120;
  c.points_per_second = 1.3e6;
  c.upper_fov = 2;
  c.lower_fov = -24.8;
  c.lower_block_channels = 32;
  c.upper_block_bottom = -8.33;
  c.lower_block_top = -8.83;
  c.emitter_height = 0.20;
  c.lower_block_emitter_height = 0.11;
  c.noise_stddev = 0.013;
  c.calibration_elevation_stddev = 0.06;
  c.calibration_azimuth_stddev = 0.05;
  c.calibration_range_stddev = 0.015;
  realSensor(c, 50, 2.0);
  c.mount = {0, 0, 1.73, 0, 0, 0};
}

void velodyneVlp16(LidarConfig& c) {
  // Velodyne VLP-16: 16 lasers 2 degrees apart, +-15 degrees, 3 cm accuracy,
  // 3 mrad beams; a tighter factory calibration than the HDL-64E's (the 3 cm are
  // the total: 2.8 cm per shot beside 1 cm a laser).
  c.channels = 16;
  c.range = 100;
  c.points_per_second = 3.0e5;
  c.upper_fov = 15;
  c.lower_fov = -15;
  c.noise_stddev = 0.028;
  c.calibration_elevation_stddev = 0.04;
  c.calibration_azimuth_stddev = 0.04;
  c.calibration_range_stddev = 0.01;
  realSensor(c, 50, 3.0);
  c.mount = {0, 0, 1.8, 0, 0, 0};
}

void ousterOs1(LidarConfig& c, double half_fov) {
  // Ouster OS1-64 in 1024x10 mode: today's 45 degree field of view, or the gen-1
  // sensor's 33.2 degrees (MulRan). Data sheet: +-3 cm, 40 m on a 10 % target,
  // 0.13 degree (2.3 mrad) beams; of the 3 cm, 1 cm is the calibration's.
  c.channels = 64;
  c.range = 120;
  c.points_per_second = 64 * 1024 * 10;
  c.upper_fov = half_fov;
  c.lower_fov = -half_fov;
  c.noise_stddev = 0.028;
  c.calibration_elevation_stddev = 0.03;
  c.calibration_azimuth_stddev = 0.03;
  c.calibration_range_stddev = 0.01;
  realSensor(c, 40, 2.3);
  c.mount = {0, 0, 1.8, 0, 0, 0};
}

void livoxAvia(LidarConfig& c) {
  // Livox Avia, solid state, in its non-repetitive mode. Data sheet: 6 lasers, a 70.4 x
  // 77.2 degree field of view, 240,000 points/s, 190 m on a 10 % target, 2 cm range
  // precision, 0.28 x 0.03 degree beams (their geometric mean here: 1.6 mrad). Livox does
  // not publish the prism rates: these two, in an irrational ratio (7 / (1 + sqrt 5)),
  // touch the rim 280 times a second a laser: one 0.1 s frame puts its petals about 1.4
  // degrees apart at the rim and hits half of the field's 0.5 degree cells, and later
  // frames fill the gaps, as the Avia's coverage grows with integration time. Mounted
  // forward-looking on the roof.
  c.channels = 6;
  c.range = 450;
  c.points_per_second = 240000;
  c.rotation_frequency = 10;
  c.horizontal_fov = 70.4;
  c.upper_fov = 38.6;
  c.lower_fov = -38.6;
  c.rosette_prism_rate = 107.0;
  c.rosette_counter_rate = 107.0 * 7 / (1 + std::sqrt(5.0));
  c.noise_stddev = 0.017;
  c.calibration_elevation_stddev = 0.03;
  c.calibration_azimuth_stddev = 0.03;
  c.calibration_range_stddev = 0.01;
  realSensor(c, 190, 1.6);
  c.mount = {0, 0, 1.8, 0, 0, 0};
}

// Each preset sets what differs from LidarConfig's defaults.
struct LidarPreset {
  const char* name;
  void (*configure)(LidarConfig&);
};
const LidarPreset kLidarPresets[] = {
    {"carla-default", carlaDefault},
    {"thesis", thesisSensor},
    {"hdl64", velodyneHdl64},
    {"vlp16", velodyneVlp16},
    {"livox-avia", livoxAvia},
    {"os1-64", [](LidarConfig& c) { ousterOs1(c, 22.5); }},
    {"os1-64-gen1", [](LidarConfig& c) { ousterOs1(c, 16.6); }},
};
}  // namespace

const std::vector<std::string>& lidarPresetNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const LidarPreset& preset : kLidarPresets) n.emplace_back(preset.name);
    return n;
  }();
  return names;
}

LidarConfig lidarPreset(const std::string& name) {
  for (const LidarPreset& preset : kLidarPresets)
    if (name == preset.name) {
      LidarConfig c;
      c.preset = name;
      preset.configure(c);
      return c;
    }
  std::string known;
  for (const auto& n : lidarPresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown LIDAR preset '" + name + "' (known: " + known + ")");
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
  requireIn("intensity_incidence_weight", c.intensity_incidence_weight, 0, 1);
  requireIn("lower_block_channels", c.lower_block_channels, 0, c.channels - 1);
  if (c.lower_block_channels > 0) {
    requireIn("upper_block_bottom", c.upper_block_bottom, c.lower_fov, c.upper_fov);
    requireIn("lower_block_top", c.lower_block_top, c.lower_fov, c.upper_block_bottom);
  }
  requireIn("rosette_prism_rate", c.rosette_prism_rate, 0, 10000);
  if (c.rosette()) {
    requireIn("rosette_counter_rate", c.rosette_counter_rate, 0, 10000, true);
    if (c.rosette_counter_rate == c.rosette_prism_rate)
      invalid("rosette_counter_rate", c.rosette_counter_rate,
              "must differ from rosette_prism_rate (equal rates sweep one line)");
    requireIn("horizontal_fov", c.horizontal_fov, 0, 180, true);
    if (c.lower_block_channels > 0) invalid("lower_block_channels", c.lower_block_channels, "must be 0 for a rosette");
  }
  requireIn("emitter_height", c.emitter_height, -1, 1);
  requireIn("lower_block_emitter_height", c.lower_block_emitter_height, -1, 1);
  requireIn("calibration_elevation_stddev", c.calibration_elevation_stddev, 0, 5);
  requireIn("calibration_azimuth_stddev", c.calibration_azimuth_stddev, 0, 5);
  requireIn("calibration_range_stddev", c.calibration_range_stddev, 0, 1);
  requireIn("calibration_seed", c.calibration_seed, 0, 9007199254740992.0);
  if (c.calibration_seed != std::floor(c.calibration_seed))
    invalid("calibration_seed", c.calibration_seed, "must be a whole number");
  requireIn("beam_divergence", c.beam_divergence, 0, 50);
  requireIn("mixed_pixel_max_gap", c.mixed_pixel_max_gap, 0, 100);
  requireIn("detection_range", c.detection_range, 0, 10000);
  requireIn("vehicle_body_length", c.vehicle_body_length, 0, 30);
  requireIn("vehicle_body_width", c.vehicle_body_width, 0, 10);
  requireIn("vehicle_body_height", c.vehicle_body_height, 0, 10);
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
      number("intensity_incidence_weight", "w of the reflectance model's 1 - w + w |cos incidence|",
             &LidarConfig::intensity_incidence_weight),
      {"lower_block_channels", "lasers of the lower block (0: one evenly spaced block)",
       [](const LidarConfig& c) { return static_cast<double>(c.lower_block_channels); },
       [](LidarConfig& c, double v) {
         if (v != std::floor(v) || v < 0 || v > 4095)
           invalid("lower_block_channels", v, "must be a whole number in [0, 4095]");
         c.lower_block_channels = static_cast<int>(v);
       }},
      number("upper_block_bottom", "elevation of the upper block's lowest laser, degrees",
             &LidarConfig::upper_block_bottom),
      number("lower_block_top", "elevation of the lower block's highest laser, degrees", &LidarConfig::lower_block_top),
      number("rosette_prism_rate", "a rosette's first prism, revolutions per second (0: a spinning head)",
             &LidarConfig::rosette_prism_rate),
      number("rosette_counter_rate", "a rosette's second prism, turning the other way, revolutions per second",
             &LidarConfig::rosette_counter_rate),
      number("emitter_height", "height the lasers (the upper block's) fire from above the sensor's origin, m",
             &LidarConfig::emitter_height),
      number("lower_block_emitter_height", "height the lower block's lasers fire from above the sensor's origin, m",
             &LidarConfig::lower_block_emitter_height),
      number("calibration_elevation_stddev", "per-laser elevation error, degrees",
             &LidarConfig::calibration_elevation_stddev),
      number("calibration_azimuth_stddev", "per-laser azimuth error, degrees",
             &LidarConfig::calibration_azimuth_stddev),
      number("calibration_range_stddev", "per-laser range offset, m", &LidarConfig::calibration_range_stddev),
      number("calibration_seed", "which sensor instance (its calibration errors)", &LidarConfig::calibration_seed),
      number("beam_divergence", "full beam divergence, mrad (footprint noise; 0: ideal rays)",
             &LidarConfig::beam_divergence),
      number("mixed_pixel_max_gap", "depth edges up to this many metres return mixed ranges (0: off)",
             &LidarConfig::mixed_pixel_max_gap),
      number("detection_range", "range where a 10 % target is detected half of the time, m (0: always)",
             &LidarConfig::detection_range),
      number("vehicle_body_length", "length of the vehicle's body under the sensor, m (0: none)",
             &LidarConfig::vehicle_body_length),
      number("vehicle_body_width", "width of the vehicle's body under the sensor, m", &LidarConfig::vehicle_body_width),
      number("vehicle_body_height", "height of the bonnet and boot above the ground, m",
             &LidarConfig::vehicle_body_height),
  };
  return parameters;
}

}  // namespace lidarloc::sim
