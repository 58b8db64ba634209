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
// (times surface reflectivity and the cosine of incidence with the "reflectivity"
// model); a point with intensity below dropoff_intensity_limit is kept with
// probability 1 - dropoff_zero_intensity * (1 - intensity / limit); the distance gets
// Gaussian noise of noise_stddev along the ray.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/geometry/carla.h"

namespace lidarloc::sim {

enum class IntensityModel {
  Carla,         // exp(-a d), exactly CARLA's
  Reflectivity,  // exp(-a d) * surface reflectivity * |cos(incidence)|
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
  // The sensor on the vehicle (CARLA convention, as relative_transform.txt).
  CarlaTransform mount{0, 0, 1.73, 0, 0, 0};

  double stepSeconds() const { return 1.0 / fps; }
  int stepsPerFrame() const;
  double framePeriod() const { return stepsPerFrame() * stepSeconds(); }
  // Rays per laser and step (CARLA rounds half away from zero).
  int raysPerChannel() const;
  std::size_t raysPerFrame() const { return static_cast<std::size_t>(raysPerChannel()) * channels; }
  // Elevation of each channel, degrees, top first.
  std::vector<double> channelElevations() const;
};

// Presets: carla-default (CARLA 0.9.x blueprint defaults), thesis (the 2019 thesis'
// sensor), hdl64 (Velodyne HDL-64E, KITTI), vlp16 (Velodyne VLP-16), os1-64 (Ouster).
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
