#include "pipeline/simulation/mesh.h"

#include <algorithm>
#include <cmath>

namespace lidarloc::sim {
namespace {

Eigen::Vector2d rotate(const Eigen::Vector2d& v, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

Eigen::Vector3f at(const Eigen::Vector2d& xy, double z) {
  return Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), static_cast<float>(z));
}

int stepsFor(double length, double max_step) { return std::max(1, static_cast<int>(std::ceil(length / max_step))); }

}  // namespace

const char* surfaceName(Surface surface) {
  switch (surface) {
    case Surface::Road:
      return "road";
    case Surface::LaneMarking:
      return "lane_marking";
    case Surface::Sidewalk:
      return "sidewalk";
    case Surface::Curb:
      return "curb";
    case Surface::Grass:
      return "grass";
    case Surface::Plaza:
      return "plaza";
    case Surface::BuildingWall:
      return "building_wall";
    case Surface::Roof:
      return "roof";
    case Surface::Pole:
      return "pole";
    case Surface::TreeTrunk:
      return "tree_trunk";
    case Surface::TreeCrown:
      return "tree_crown";
    case Surface::Hedge:
      return "hedge";
    case Surface::ParkedCar:
      return "parked_car";
    case Surface::TrafficCar:
      return "traffic_car";
    case Surface::Sign:
      return "sign";
    case Surface::StreetFurniture:
      return "street_furniture";
    case Surface::Balcony:
      return "balcony";
  }
  return "?";
}

void TriangleMesh::append(const TriangleMesh& other) {
  const auto offset = static_cast<std::uint32_t>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  surface.insert(surface.end(), other.surface.begin(), other.surface.end());
  reflectivity.insert(reflectivity.end(), other.reflectivity.begin(), other.reflectivity.end());
  colour.insert(colour.end(), other.colour.begin(), other.colour.end());
}

std::array<std::size_t, kSurfaceCount> TriangleMesh::surfaceHistogram() const {
  std::array<std::size_t, kSurfaceCount> counts{};
  for (Surface s : surface) ++counts[static_cast<int>(s)];
  return counts;
}

std::uint32_t MeshBuilder::vertex(const Eigen::Vector3f& p) {
  mesh_.vertices.push_back(p);
  return static_cast<std::uint32_t>(mesh_.vertices.size() - 1);
}

void MeshBuilder::triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, const Material& m) {
  mesh_.triangles.push_back({a, b, c});
  mesh_.surface.push_back(m.surface);
  mesh_.reflectivity.push_back(m.reflectivity);
  mesh_.colour.push_back(m.colour);
}

void MeshBuilder::quad(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d, const Material& m) {
  triangle(a, b, c, m);
  triangle(a, c, d, m);
}

void MeshBuilder::box(const Eigen::Vector2d& centre, const Eigen::Vector2d& half, double yaw, double z0, double z1,
                      const Material& m, const Material& top_material) {
  const Eigen::Vector2d corners[4] = {
      centre + rotate({-half.x(), -half.y()}, yaw), centre + rotate({half.x(), -half.y()}, yaw),
      centre + rotate({half.x(), half.y()}, yaw), centre + rotate({-half.x(), half.y()}, yaw)};
  std::uint32_t bottom[4], top[4];
  for (int i = 0; i < 4; ++i) {
    bottom[i] = vertex(at(corners[i], z0));
    top[i] = vertex(at(corners[i], z1));
  }
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    quad(bottom[i], bottom[j], top[j], top[i], m);
  }
  quad(top[0], top[1], top[2], top[3], top_material);
}

void MeshBuilder::prism(const Eigen::Vector2d& centre, double radius, int sides, double z0, double z1,
                        const Material& m) {
  std::vector<std::uint32_t> bottom(sides), top(sides);
  for (int i = 0; i < sides; ++i) {
    const double a = 2 * M_PI * i / sides;
    const Eigen::Vector2d p = centre + radius * Eigen::Vector2d(std::cos(a), std::sin(a));
    bottom[i] = vertex(at(p, z0));
    top[i] = vertex(at(p, z1));
  }
  for (int i = 0; i < sides; ++i) {
    const int j = (i + 1) % sides;
    quad(bottom[i], bottom[j], top[j], top[i], m);
  }
  for (int i = 1; i + 1 < sides; ++i) triangle(top[0], top[i], top[i + 1], m);
}

void MeshBuilder::ellipsoid(const Eigen::Vector3d& c, const Eigen::Vector3d& r, int segments, int rings,
                            const Material& m) {
  const std::uint32_t south = vertex(Eigen::Vector3d(c.x(), c.y(), c.z() - r.z()).cast<float>());
  std::vector<std::uint32_t> ring_start;
  for (int k = 1; k < rings; ++k) {
    const double polar = M_PI * k / rings;  // from the south pole
    ring_start.push_back(static_cast<std::uint32_t>(mesh_.vertices.size()));
    for (int i = 0; i < segments; ++i) {
      const double a = 2 * M_PI * i / segments;
      vertex(Eigen::Vector3d(c.x() + r.x() * std::sin(polar) * std::cos(a),
                             c.y() + r.y() * std::sin(polar) * std::sin(a), c.z() - r.z() * std::cos(polar))
                 .cast<float>());
    }
  }
  const std::uint32_t north = vertex(Eigen::Vector3d(c.x(), c.y(), c.z() + r.z()).cast<float>());
  auto ringVertex = [&](std::size_t ring, int i) {
    return ring_start[ring] + static_cast<std::uint32_t>(i % segments);
  };
  for (int i = 0; i < segments; ++i) {
    triangle(south, ringVertex(0, i + 1), ringVertex(0, i), m);
    triangle(north, ringVertex(ring_start.size() - 1, i), ringVertex(ring_start.size() - 1, i + 1), m);
  }
  for (std::size_t k = 0; k + 1 < ring_start.size(); ++k)
    for (int i = 0; i < segments; ++i)
      quad(ringVertex(k, i), ringVertex(k, i + 1), ringVertex(k + 1, i + 1), ringVertex(k + 1, i), m);
}

void MeshBuilder::gableRoof(const Eigen::Vector2d& centre, const Eigen::Vector2d& half_size, double yaw, double eave_z,
                            double ridge_height, const Material& wall, const Material& roof) {
  // The ridge runs along the local x axis, the longer side.
  Eigen::Vector2d half = half_size;
  double ridge_yaw = yaw;
  if (half.y() > half.x()) {
    std::swap(half.x(), half.y());
    ridge_yaw += M_PI / 2;
  }
  auto world = [&](double lx, double ly) -> Eigen::Vector2d { return centre + rotate({lx, ly}, ridge_yaw); };
  const double ridge_z = eave_z + ridge_height;
  const std::uint32_t e0 = vertex(at(world(-half.x(), -half.y()), eave_z));
  const std::uint32_t e1 = vertex(at(world(half.x(), -half.y()), eave_z));
  const std::uint32_t e2 = vertex(at(world(half.x(), half.y()), eave_z));
  const std::uint32_t e3 = vertex(at(world(-half.x(), half.y()), eave_z));
  const std::uint32_t r0 = vertex(at(world(-half.x(), 0), ridge_z));
  const std::uint32_t r1 = vertex(at(world(half.x(), 0), ridge_z));
  quad(e0, e1, r1, r0, roof);
  quad(e2, e3, r0, r1, roof);
  triangle(e1, e2, r1, wall);
  triangle(e3, e0, r0, wall);
}

void MeshBuilder::heightSurface(const Eigen::Vector2d& min, const Eigen::Vector2d& max, double max_cell,
                                const std::function<double(double, double)>& height, double offset, const Material& m) {
  const int nx = stepsFor(max.x() - min.x(), max_cell), ny = stepsFor(max.y() - min.y(), max_cell);
  const auto first = static_cast<std::uint32_t>(mesh_.vertices.size());
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = min.x() + (max.x() - min.x()) * i / nx, y = min.y() + (max.y() - min.y()) * j / ny;
      vertex(at({x, y}, height(x, y) + offset));
    }
  auto id = [&](int i, int j) { return first + static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) quad(id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1), m);
}

void MeshBuilder::groundBand(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double max_step,
                             const std::function<double(double, double)>& height, double bottom, double top,
                             const Material& m) {
  const int n = stepsFor((b - a).norm(), max_step);
  std::uint32_t prev_low = 0, prev_high = 0;
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / n);
    const double h = height(p.x(), p.y());
    const std::uint32_t low = vertex(at(p, h + bottom)), high = vertex(at(p, h + top));
    if (i > 0) quad(prev_low, prev_high, high, low, m);
    prev_low = low;
    prev_high = high;
  }
}

void MeshBuilder::groundStrip(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width, double max_step,
                              const std::function<double(double, double)>& height, double offset, const Material& m) {
  const double length = (b - a).norm();
  if (length <= 0) return;
  const Eigen::Vector2d dir = (b - a) / length;
  const Eigen::Vector2d side = 0.5 * width * Eigen::Vector2d(-dir.y(), dir.x());
  const int n = stepsFor(length, max_step);
  std::uint32_t prev_right = 0, prev_left = 0;
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / n);
    const Eigen::Vector2d r = p - side, l = p + side;
    const std::uint32_t right = vertex(at(r, height(r.x(), r.y()) + offset));
    const std::uint32_t left = vertex(at(l, height(l.x(), l.y()) + offset));
    if (i > 0) quad(prev_right, right, left, prev_left, m);
    prev_right = right;
    prev_left = left;
  }
}

}  // namespace lidarloc::sim
