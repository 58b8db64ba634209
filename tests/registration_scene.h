#pragma once
// A small structured street for registration tests: ground, two building fronts with
// recesses, a cross wall ahead, boxes and poles, sampled at random on the surfaces.
// Scans of it from known poses give registration a known answer; independent random
// subsets per scan keep the two scans of a pair from being copies of each other.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc::test {

class StreetScene {
 public:
  explicit StreetScene(std::uint32_t seed = 7, double points_per_m2 = 8) : rng_(seed), density_(points_per_m2) {
    const float ground = -1.7f;
    addPatch(2, ground, 0, -40, 80, 1, -12, 24, 80 * 24);  // road and pavements
    for (float side : {-1.f, 1.f}) {
      // Building fronts with recessed doorways every 8 m.
      for (float x = -40; x < 40; x += 8) {
        addBox({x, side * 10.5f - 0.5f, ground}, {x + 6, side * 10.5f + 0.5f, 7});
        addBox({x + 6, side * 11.5f - 0.5f, ground}, {x + 8, side * 11.5f + 0.5f, 7});
      }
    }
    addBox({30, -10, ground}, {31, 10, 5});  // cross wall ahead
    std::uniform_real_distribution<float> along(-25, 25), across(-8, 8), size(0.8f, 2.5f);
    for (int i = 0; i < 10; ++i) {
      const Eigen::Vector3f corner(along(rng_), across(rng_), ground);
      addBox(corner, corner + Eigen::Vector3f(size(rng_), size(rng_), size(rng_)));
    }
    for (int i = 0; i < 12; ++i) addPole({along(rng_), (i % 2 ? 1.f : -1.f) * 8.5f, ground}, 0.15f, 5.f);
  }

  const std::vector<Eigen::Vector3f>& points() const { return world_; }

  // The scene seen from sensor pose: a random share `keep` of the points within
  // max_range, in the sensor frame.
  PointCloud scan(const Pose& sensor, std::uint32_t seed, double keep = 0.9, double max_range = 45) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    const Eigen::Isometry3f to_sensor = sensor.inverse().cast<float>();
    PointCloud cloud;
    for (const Eigen::Vector3f& w : world_) {
      if (u(rng) > keep) continue;
      const Eigen::Vector3f p = to_sensor * w;
      if (p.norm() > max_range) continue;
      cloud.points.push_back(p);
      cloud.intensity.push_back(0.5f);
    }
    return cloud;
  }

  // Random points in the scene's bounding box: a scan that matches nothing.
  static PointCloud noise(std::size_t n, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> x(-40, 40), y(-12, 12), z(-1.7f, 7);
    PointCloud cloud;
    for (std::size_t i = 0; i < n; ++i) {
      cloud.points.emplace_back(x(rng), y(rng), z(rng));
      cloud.intensity.push_back(0.f);
    }
    return cloud;
  }

 private:
  // Samples the faces of an axis-aligned box.
  void addBox(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
    const Eigen::Vector3f d = hi - lo;
    for (int axis = 0; axis < 3; ++axis) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const double area = d[a] * d[b];
      for (float face : {lo[axis], hi[axis]}) addPatch(axis, face, a, lo[a], d[a], b, lo[b], d[b], area);
    }
  }
  void addPatch(int axis, float face, int a, float a0, float da, int b, float b0, float db, double area) {
    std::uniform_real_distribution<float> u(0, 1);
    const auto n = static_cast<std::size_t>(area * density_);
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Vector3f p;
      p[axis] = face;
      p[a] = a0 + da * u(rng_);
      p[b] = b0 + db * u(rng_);
      world_.push_back(p);
    }
  }
  void addPole(const Eigen::Vector3f& base, float radius, float height) {
    std::uniform_real_distribution<float> u(0, 1);
    const auto n = static_cast<std::size_t>(2 * M_PI * radius * height * density_ * 4);
    for (std::size_t i = 0; i < n; ++i) {
      const float angle = static_cast<float>(2 * M_PI) * u(rng_);
      world_.push_back(base + Eigen::Vector3f(radius * std::cos(angle), radius * std::sin(angle), height * u(rng_)));
    }
  }

  std::mt19937 rng_;
  double density_;
  std::vector<Eigen::Vector3f> world_;
};

// A rigid motion typical of 10 Hz urban driving (T_prev_curr).
inline Pose drivingMotion(double forward = 0.4) {
  return makePose(Eigen::Vector3d(forward, 0.05, 0.01), RollPitchYaw{0.002, -0.003, 1.0 * M_PI / 180});
}

// A folder-of-scans recording: NNNNNN.ply scans (binary) + poses.txt (KITTI), the
// sensor moving by `motion` every frame. replace(frame index) may swap in a scan.
inline std::vector<Pose> writeScanFolder(const std::filesystem::path& dir, const StreetScene& scene, std::size_t frames,
                                         const Pose& motion,
                                         const std::vector<std::pair<std::size_t, PointCloud>>& replacements = {}) {
  std::filesystem::create_directories(dir);
  std::vector<Pose> poses;
  Pose pose = makePose(Eigen::Vector3d(-6, 0, 0), RollPitchYaw{});
  for (std::size_t i = 0; i < frames; ++i) {
    poses.push_back(pose);
    PointCloud cloud = scene.scan(pose, static_cast<std::uint32_t>(100 + i));
    for (const auto& [index, replacement] : replacements)
      if (index == i) cloud = replacement;
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.ply", i);
    writePly(dir / name, cloud, PlyFormat::BinaryLittleEndian);
    pose = pose * motion;
  }
  writeKittiPoses(dir / "poses.txt", poses);
  return poses;
}

inline double translationError(const Pose& estimate, const Pose& truth) {
  return (truth.inverse() * estimate).translation().norm();
}
inline double rotationErrorDeg(const Pose& estimate, const Pose& truth) {
  return rotationAngle((truth.inverse() * estimate).linear()) * 180 / M_PI;
}

}  // namespace lidarloc::test
