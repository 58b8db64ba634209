#include "pipeline/simulation/vehicles.h"

#include <cmath>

#include "pipeline/simulation/town.h"

namespace lidarloc::sim {

const std::vector<CarShape>& carShapes() {
  static const std::vector<CarShape> shapes = {
      {"compact", 3.9, 1.75, 1.45},
      {"sedan", 4.7, 1.85, 1.45},
      {"suv", 4.8, 1.95, 1.75},
      {"van", 5.2, 2.0, 2.1},
  };
  return shapes;
}

const CarShape& randomCarShape(Rng& rng) {
  // Sedans and compacts are the most common.
  static const int weights[] = {3, 4, 2, 1};
  int pick = rng.below(10);
  for (int i = 0; i < 4; ++i) {
    if (pick < weights[i]) return carShapes()[i];
    pick -= weights[i];
  }
  return carShapes()[1];
}

Material randomCarPaint(Rng& rng, Surface surface) {
  struct Paint {
    Rgb colour;
    float reflectivity;
  };
  static const Paint paints[] = {
      {{235, 235, 235}, 0.70f}, {{170, 172, 176}, 0.55f}, {{25, 25, 28}, 0.08f},   {{170, 30, 30}, 0.35f},
      {{30, 60, 140}, 0.22f},   {{95, 98, 102}, 0.30f},   {{200, 180, 60}, 0.50f}, {{40, 90, 50}, 0.20f},
  };
  const Paint& p = paints[rng.below(8)];
  return {surface, p.reflectivity, p.colour};
}

TriangleMesh carModel(const CarShape& shape, const Material& paint, Surface surface, bool licence_plates) {
  TriangleMesh mesh;
  MeshBuilder b(mesh);
  const Material glass{surface, 0.10f, {45, 55, 65}};
  const Material tyre{surface, 0.05f, {20, 20, 20}};
  const double l = shape.length, w = shape.width, h = shape.height;
  const double clearance = 0.18, body_top = clearance + 0.5 * h;
  b.box({0, 0}, {0.5 * l, 0.5 * w}, 0, clearance, body_top, paint);
  // The cabin sits a little behind the middle, as on most cars.
  b.box({-0.08 * l, 0}, {0.28 * l, 0.5 * w - 0.08}, 0, body_top, h, glass, paint);
  const double wheel_radius = 0.32;
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      b.box({sx * 0.5 * shape.wheelbase(), sy * (0.5 * w - 0.15)}, {wheel_radius, 0.12}, 0, 0, 2 * wheel_radius, tyre);
  if (licence_plates) {
    // Retroreflective sheeting: the sensor's intensity saturates on it.
    const Material plate{surface, 4.0f, {230, 230, 225}};
    for (int sx : {-1, 1}) b.box({sx * (0.5 * l + 0.01), 0}, {0.01, 0.26}, 0, clearance + 0.2, clearance + 0.31, plate);
  }
  return mesh;
}

void appendTransformed(TriangleMesh& target, const TriangleMesh& model, const Eigen::Isometry3d& pose) {
  const auto offset = static_cast<std::uint32_t>(target.vertices.size());
  const Eigen::Isometry3f pose_f = pose.cast<float>();
  for (const auto& v : model.vertices) target.vertices.push_back(pose_f * v);
  for (const auto& t : model.triangles) target.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  target.surface.insert(target.surface.end(), model.surface.begin(), model.surface.end());
  target.reflectivity.insert(target.reflectivity.end(), model.reflectivity.begin(), model.reflectivity.end());
  target.colour.insert(target.colour.end(), model.colour.begin(), model.colour.end());
}

Eigen::Isometry3d groundedPose(const Town& town, const Eigen::Vector2d& xy, double heading, double wheelbase,
                               double track) {
  const Eigen::Vector2d forward(std::cos(heading), std::sin(heading));
  const Eigen::Vector2d left(-forward.y(), forward.x());
  auto onGround = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector3d(p.x(), p.y(), town.groundHeight(p.x(), p.y()));
  };
  const Eigen::Vector3d front = onGround(xy + 0.5 * wheelbase * forward),
                        rear = onGround(xy - 0.5 * wheelbase * forward);
  const Eigen::Vector3d left_side = onGround(xy + 0.5 * track * left), right_side = onGround(xy - 0.5 * track * left);
  const Eigen::Vector3d up = (front - rear).cross(left_side - right_side).normalized();
  const Eigen::Vector3d x = ((front - rear) - (front - rear).dot(up) * up).normalized();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = up.cross(x);
  pose.linear().col(2) = up;
  pose.translation() = onGround(xy);
  return pose;
}

}  // namespace lidarloc::sim
