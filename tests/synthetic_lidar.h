#pragma once
// Test helper: a synthetic street (ground plane, buildings as yawed boxes, poles as
// vertical cylinders) along a drive, and a spinning multi-beam LIDAR that samples it
// by ray casting, optionally moving during the sweep (per-point times, sweep ending
// at the frame timestamp like the simulator's).
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::test {

struct SceneBox {
  Eigen::Vector2d centre;
  Eigen::Vector3d half;  // half extents; the box stands on the ground (z in [0, 2 half.z])
  double yaw = 0;
};

struct ScenePole {
  Eigen::Vector2d centre;
  double radius = 0.2;
  double height = 6;
};

class SyntheticStreet {
 public:
  // Any scene of boxes and poles on the ground.
  static SyntheticStreet of(std::vector<SceneBox> boxes, std::vector<ScenePole> poles = {}) {
    SyntheticStreet scene;
    scene.boxes_ = std::move(boxes);
    scene.poles_ = std::move(poles);
    return scene;
  }

  // Buildings on both sides of the drive (with gaps between them), poles along the
  // kerbs, parked cars and kiosks, all at least 3 m from the path, which is extended
  // straight by `margin` metres before its start and after its end.
  static SyntheticStreet along(const std::vector<Pose>& path, unsigned seed, double margin = 60) {
    struct Station {
      Eigen::Vector2d at, forward;
    };
    std::vector<Station> stations;
    auto stationOf = [](const Pose& p) {
      return Station{p.translation().head<2>(), p.linear().col(0).head<2>().normalized()};
    };
    const Station first = stationOf(path.front()), last = stationOf(path.back());
    for (double s = margin; s > 0; s -= 1) stations.push_back({first.at - s * first.forward, first.forward});
    for (const Pose& p : path) stations.push_back(stationOf(p));
    for (double s = 1; s <= margin; s += 1) stations.push_back({last.at + s * last.forward, last.forward});

    SyntheticStreet street;
    std::mt19937 rng(seed);
    auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
    double next_building[2] = {0, 0}, next_pole[2] = {uniform(0, 10), uniform(0, 10)}, next_car[2] = {5, 12};
    double next_kiosk[2] = {uniform(0, 20), uniform(0, 20)};
    double travelled = 0;
    for (std::size_t i = 0; i < stations.size(); ++i) {
      if (i > 0) travelled += (stations[i].at - stations[i - 1].at).norm();
      const Eigen::Vector2d& at = stations[i].at;
      const Eigen::Vector2d& forward = stations[i].forward;
      const Eigen::Vector2d left(-forward.y(), forward.x());
      const double heading = std::atan2(forward.y(), forward.x());
      for (int side = 0; side < 2; ++side) {
        const double sign = side == 0 ? 1.0 : -1.0;
        if (travelled >= next_building[side]) {
          const double length = uniform(5, 14), depth = uniform(6, 14);
          const double offset = uniform(9, 14) + depth / 2;
          street.boxes_.push_back({at + forward * (length / 2) + sign * offset * left,
                                   {length / 2, depth / 2, uniform(3, 9)},
                                   heading + uniform(-0.3, 0.3)});
          next_building[side] = travelled + length + uniform(2, 8);
        }
        if (travelled >= next_pole[side]) {
          street.poles_.push_back({at + sign * uniform(5.5, 7) * left, uniform(0.12, 0.3), uniform(4, 8)});
          next_pole[side] = travelled + uniform(6, 12);
        }
        if (travelled >= next_car[side]) {
          street.boxes_.push_back(
              {at + sign * uniform(3.8, 4.5) * left, {2.2, 0.9, 0.75}, heading + uniform(-0.1, 0.1)});
          next_car[side] = travelled + uniform(8, 25);
        }
        if (travelled >= next_kiosk[side]) {
          street.boxes_.push_back({at + sign * uniform(6.5, 8) * left,
                                   {uniform(0.5, 1.5), uniform(0.5, 1.5), uniform(0.5, 1.5)},
                                   uniform(-M_PI, M_PI)});
          next_kiosk[side] = travelled + uniform(10, 25);
        }
      }
    }
    return street;
  }

  // Distance along the ray (unit direction) to the first surface, or infinity.
  double cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const {
    double best = max_range;
    if (dir.z() < -1e-9) best = std::min(best, -origin.z() / dir.z());  // ground z = 0
    for (const SceneBox& b : boxes_) best = std::min(best, castBox(b, origin, dir, best));
    for (const ScenePole& p : poles_) best = std::min(best, castPole(p, origin, dir, best));
    return best < max_range ? best : std::numeric_limits<double>::infinity();
  }

  // The objects that can be within `radius` of a point (for faster casting).
  SyntheticStreet near(const Eigen::Vector3d& at, double radius) const {
    SyntheticStreet out;
    for (const SceneBox& b : boxes_)
      if ((b.centre - at.head<2>()).norm() < radius + b.half.head<2>().norm()) out.boxes_.push_back(b);
    for (const ScenePole& p : poles_)
      if ((p.centre - at.head<2>()).norm() < radius + p.radius) out.poles_.push_back(p);
    return out;
  }

 private:
  static double castBox(const SceneBox& b, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double best) {
    const double c = std::cos(-b.yaw), s = std::sin(-b.yaw);
    const Eigen::Vector2d o2 = origin.head<2>() - b.centre;
    const Eigen::Vector3d o(c * o2.x() - s * o2.y(), s * o2.x() + c * o2.y(), origin.z() - b.half.z());
    const Eigen::Vector3d d(c * dir.x() - s * dir.y(), s * dir.x() + c * dir.y(), dir.z());
    double t_near = 0, t_far = best;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-12) {
        if (std::abs(o[a]) > b.half[a]) return best;
        continue;
      }
      double t0 = (-b.half[a] - o[a]) / d[a], t1 = (b.half[a] - o[a]) / d[a];
      if (t0 > t1) std::swap(t0, t1);
      t_near = std::max(t_near, t0);
      t_far = std::min(t_far, t1);
      if (t_near > t_far) return best;
    }
    return t_near > 0 ? t_near : best;
  }

  static double castPole(const ScenePole& p, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double best) {
    const Eigen::Vector2d o = origin.head<2>() - p.centre;
    const Eigen::Vector2d d = dir.head<2>();
    const double a = d.squaredNorm();
    if (a < 1e-12) return best;
    const double half_b = o.dot(d), c = o.squaredNorm() - p.radius * p.radius;
    const double disc = half_b * half_b - a * c;
    if (disc < 0) return best;
    const double t = (-half_b - std::sqrt(disc)) / a;
    if (t <= 0 || t >= best) return best;
    const double z = origin.z() + t * dir.z();
    return z >= 0 && z <= p.height ? t : best;
  }

  std::vector<SceneBox> boxes_;
  std::vector<ScenePole> poles_;
};

struct LidarModel {
  int rings = 32;
  int columns = 900;
  double lowest_elevation_deg = -24;
  double highest_elevation_deg = 4;
  double max_range = 100;
  double range_noise = 0.02;  // [m] standard deviation
  double period = 0.1;        // [s] one revolution
};

// One sweep. sensorPoseAt(t) gives the sensor pose at time t in [-period, 0] (t = 0
// is the frame timestamp, at the end of the sweep); each point is expressed in the
// sensor frame of its own firing time, and its time is stored when with_time is set.
template <typename PoseAt>
PointCloud sampleSweep(const SyntheticStreet& street, const LidarModel& lidar, PoseAt sensorPoseAt, bool with_time,
                       std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, lidar.range_noise);
  const SyntheticStreet local_street = street.near(sensorPoseAt(0.0).translation(), lidar.max_range + 30);
  PointCloud cloud;
  cloud.reserve(static_cast<std::size_t>(lidar.rings) * lidar.columns, with_time);
  for (int c = 0; c < lidar.columns; ++c) {
    const double t = -lidar.period + lidar.period * (c + 1) / lidar.columns;
    const Pose pose = sensorPoseAt(t);
    const double azimuth = 2 * M_PI * c / lidar.columns;
    for (int r = 0; r < lidar.rings; ++r) {
      const double elevation = (lidar.lowest_elevation_deg +
                                (lidar.highest_elevation_deg - lidar.lowest_elevation_deg) * r / (lidar.rings - 1)) *
                               kRadiansPerDegree;
      const Eigen::Vector3d local(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                  std::sin(elevation));
      const double range = local_street.cast(pose.translation(), pose.linear() * local, lidar.max_range);
      if (!std::isfinite(range)) continue;
      cloud.points.push_back((local * (range + noise(rng))).cast<float>());
      cloud.intensity.push_back(0);
      if (with_time) cloud.time.push_back(static_cast<float>(t));
    }
  }
  return cloud;
}

}  // namespace lidarloc::test

namespace lidarloc::test {

// A planar drive at a constant speed whose yaw rate swings sinusoidally. Within frame
// k the body moves with constant forward speed and yaw rate (an exact circular arc);
// poses[k] is the sensor pose at the end of sweep k.
struct SyntheticDrive {
  std::vector<Pose> poses;
  std::vector<double> yaw_rates;  // [rad/s] during sweep k
  double speed = 10;              // [m/s]
  double period = 0.1;            // [s]

  // The sensor pose at time t in [-period, 0] relative to the end of sweep k.
  Pose poseAt(std::size_t k, double t) const { return poses[k] * arc(speed, yaw_rates[k], t); }

  static Pose arc(double speed, double yaw_rate, double t) {
    const double yaw = yaw_rate * t;
    Pose m = Pose::Identity();
    m.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    m.translation() = std::abs(yaw_rate) < 1e-12 ? Eigen::Vector3d(speed * t, 0, 0)
                                                 : Eigen::Vector3d(speed * std::sin(yaw) / yaw_rate,
                                                                   speed * (1 - std::cos(yaw)) / yaw_rate, 0);
    return m;
  }

  static SyntheticDrive curvy(std::size_t frames, double speed, double max_yaw_rate, double sensor_height,
                              double period = 0.1) {
    SyntheticDrive drive;
    drive.speed = speed;
    drive.period = period;
    Pose pose = Pose::Identity();
    pose.translation().z() = sensor_height;
    for (std::size_t k = 0; k < frames; ++k) {
      const double yaw_rate = max_yaw_rate * std::sin(2 * M_PI * static_cast<double>(k) / 60.0);
      if (k > 0) pose = pose * arc(speed, yaw_rate, period);
      drive.poses.push_back(pose);
      drive.yaw_rates.push_back(yaw_rate);
    }
    return drive;
  }
};

}  // namespace lidarloc::test
