#pragma once
// The simulated LIDAR, parameterised like CARLA's ray-cast sensor
// (sensor.lidar.ray_cast): `channels` lasers at evenly spaced elevations from
// upper_fov down to lower_fov, spinning at rotation_frequency, firing
// points_per_second rays in total, out to `range` metres.
//
// Timing, as in CARLA with a fixed simulation step of 1/fps seconds: each step casts
// points_per_second / fps rays (points_per_second / fps / channels per laser) while
// the head turns by rotation_frequency * horizontal_fov / fps degrees. A frame (one
// written scan) holds the rays of the step that ends at its timestamp; frames are
// written every max(sensor_tick, 1/fps) seconds, rounded to whole steps. With fps
// equal to rotation_frequency (all presets) every frame is one full sweep.
//
// Postprocessing as CARLA's: a ray is dropped before casting with probability
// dropoff_general_rate; intensity = exp(-atmosphere_attenuation_rate * distance)
// (times surface reflectivity and an incidence term with the other models); a point
// with intensity below dropoff_intensity_limit is kept with probability
// 1 - dropoff_zero_intensity * (1 - intensity / limit); the distance gets Gaussian
// noise of noise_stddev along the ray.
//
// The real-sensor presets (hdl64, vlp16, livox-avia, os1-64, os1-64-gen1) add the physics
// of a real LIDAR, each model off at 0 (docs/simulator.md):
// - beam layout: the HDL-64E's two blocks (lower_block_*), each firing from its own
//   height above the sensor's origin (emitter_height, lower_block_emitter_height);
// - per-laser calibration error, fixed per sensor by calibration_seed: the laser fires
//   at its true elevation and azimuth but the point is computed with the nominal ones,
//   and its range is off by a fixed offset (calibration_*_stddev);
// - the beam footprint (beam_divergence): range noise grows with range and grazing
//   incidence, and a footprint that straddles a depth edge returns a mixed range
//   (mixed_pixel_max_gap);
// - detection: a return is lost with a probability set by its received power,
//   reflectivity * incidenceTerm / distance^2 (the intensity model's incidence term),
//   half of the time for a 10 % target at normal incidence at detection_range;
// - the "reflectance" intensity model: reflectivity with a weak incidence term,
//   retroreflectors saturate;
// - the vehicle's own body (vehicle_body_*): the beams that hit the bonnet or the boot
//   bring nothing back (KITTI's sweeps have no points on the car).
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/geometry/carla.h"

namespace lidarloc::sim {

enum class IntensityModel {
  Carla,         // exp(-a d), exactly CARLA's
  Reflectivity,  // exp(-a d) * surface reflectivity * |cos(incidence)|
  // exp(-a d) * surface reflectivity * (1 - w + w |cos(incidence)|), w =
  // intensity_incidence_weight, at most 1: what a calibrated sensor reports.
  Reflectance,
};
const char* intensityModelName(IntensityModel model);

struct LidarConfig {
  std::string preset = "hdl64";  // the preset these values started from
  int channels = 64;
  double range = 120;  // m
  double points_per_second = 1.3e6;
  double rotation_frequency = 10;           // Hz
  double upper_fov = 2, lower_fov = -24.8;  // degrees
  double horizontal_fov = 360;              // degrees
  double fps = 10;                          // simulation steps per second
  double sensor_tick = 0;                   // s between frames; 0 = every step
  double noise_stddev = 0;                  // m, along the ray
  double dropoff_general_rate = 0;
  double dropoff_intensity_limit = 1;
  double dropoff_zero_intensity = 0;
  double atmosphere_attenuation_rate = 0.004;  // 1/m
  IntensityModel intensity_model = IntensityModel::Reflectivity;
  double intensity_incidence_weight = 0.2;
  // Beam layout: with lower_block_channels > 0, the top channels - lower_block_channels
  // lasers are spaced evenly from upper_fov down to upper_block_bottom, the rest from
  // lower_block_top down to lower_fov.
  int lower_block_channels = 0;
  double upper_block_bottom = 0, lower_block_top = 0;  // degrees
  // Where the lasers fire from, m above the sensor frame's origin: every laser's, or the
  // upper block's with two blocks, and the lower block's. The sensor reports its points
  // in that frame, so their elevation seen from its origin is not their laser's.
  double emitter_height = 0, lower_block_emitter_height = 0;
  // Scan pattern: with rosette_prism_rate 0, a spinning head whose azimuth turns at
  // rotation_frequency. Above 0, a solid-state rosette (Livox's non-repetitive scan):
  // each laser is steered by two wedge prisms turning in opposite senses at
  // rosette_prism_rate and rosette_counter_rate revolutions per second, each deflecting it
  // by half the field; together they sweep an ellipse horizontal_fov wide and from
  // lower_fov to upper_fov high, densest at its centre. Laser k's pattern is turned by
  // k / channels of a revolution about the centre. Rates in an irrational ratio never
  // repeat the pattern.
  double rosette_prism_rate = 0, rosette_counter_rate = 0;  // Hz
  // Per-laser intrinsic calibration error (standard deviations; 0 = exact).
  double calibration_elevation_stddev = 0;  // degrees
  double calibration_azimuth_stddev = 0;    // degrees
  double calibration_range_stddev = 0;      // m
  double calibration_seed = 1;              // one sensor instance
  double beam_divergence = 0;               // mrad, full angle; 0 = an ideal ray
  double mixed_pixel_max_gap = 0;           // m; depth edges up to this give mixed ranges; 0 = off
  double detection_range = 0;               // m, see above; 0 = every hit is detected
  // The vehicle's body under a roof sensor: a box in the vehicle frame, centred on its
  // origin (on the ground under its centre), as high as the bonnet and boot and as wide
  // as their crest. The roof under a rack-mounted sensor lies inside the cone below its
  // lowest beam. Only a sensor above the box sees it. 0 = no body.
  double vehicle_body_length = 0, vehicle_body_width = 0, vehicle_body_height = 0;  // m
  // The sensor on the vehicle (CARLA convention, as relative_transform.txt).
  CarlaTransform mount{0, 0, 1.73, 0, 0, 0};

  double stepSeconds() const { return 1.0 / fps; }
  int stepsPerFrame() const;
  double framePeriod() const { return stepsPerFrame() * stepSeconds(); }
  // Rays per laser and step (CARLA rounds half away from zero).
  int raysPerChannel() const;
  std::size_t raysPerFrame() const { return static_cast<std::size_t>(raysPerChannel()) * channels; }
  // Nominal elevation of each channel, degrees, top first.
  std::vector<double> channelElevations() const;
  // Each channel's emitter height (see emitter_height), m, top first.
  std::vector<double> channelEmitterHeights() const;
  bool rosette() const { return rosette_prism_rate > 0; }
  // Where a rosette's laser points at time t (s): nominal azimuth (CARLA's sense, towards
  // +y right) and elevation, degrees.
  std::pair<double, double> rosetteDirection(int channel, double t) const;
  // The angle between one laser's consecutive rays, radians (a rosette's on average).
  double raySpacing() const;
};

// How the received power (and the reflectivity and reflectance intensities) falls off
// with incidence: |cos| for the Carla and Reflectivity models, 1 - w + w |cos| for
// Reflectance.
double incidenceTerm(const LidarConfig& config, double cos_incidence);

// One laser's calibration error, as drawn for a sensor instance.
struct LaserCalibrationError {
  double elevation = 0, azimuth = 0;  // degrees, true minus nominal
  double range = 0;                   // m, measured minus true
};
std::vector<LaserCalibrationError> laserCalibrationErrors(const LidarConfig& config);

// The same sensor without its real-sensor models: even beam spacing, exact
// calibration, ideal rays, every hit detected, CARLA's intensity model kept or the
// "reflectivity" one.
LidarConfig idealSensor(LidarConfig config);

// Presets: carla-default (CARLA 0.9.x blueprint defaults), thesis (the 2019 thesis'
// sensor), hdl64 (Velodyne HDL-64E, KITTI), vlp16 (Velodyne VLP-16), livox-avia (a
// solid-state rosette like Livox's Avia), os1-64 (Ouster
// OS1-64, 45 degree field of view), os1-64-gen1 (the 33.2 degree gen-1 sensor of MulRan).
LidarConfig lidarPreset(const std::string& name);
const std::vector<std::string>& lidarPresetNames();

// Throws lidarloc::Error naming the parameter and its allowed values.
void validate(const LidarConfig& config);

// Every numeric parameter by its CARLA attribute name, for the command line and
// recording.json.
struct LidarParameter {
  const char* name;
  const char* help;
  std::function<double(const LidarConfig&)> get;
  std::function<void(LidarConfig&, double)> set;
};
const std::vector<LidarParameter>& lidarParameters();

}  // namespace lidarloc::sim
