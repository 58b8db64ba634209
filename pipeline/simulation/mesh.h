#pragma once
// The simulator's world geometry: an indexed triangle mesh in lidarloc's right-handed
// world frame (x east, y north, z up, metres), with per-triangle surface class,
// LIDAR reflectivity and display colour.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace lidarloc::sim {

enum class Surface : std::uint8_t {
  Road,
  LaneMarking,
  Sidewalk,
  Curb,
  Grass,
  Plaza,
  BuildingWall,
  Roof,
  Pole,
  TreeTrunk,
  TreeCrown,
  Hedge,
  ParkedCar,
  TrafficCar,
  Sign,             // retroreflective sheeting
  StreetFurniture,  // bins, benches, bollards, fences
  Balcony,          // slabs and railings on facades
};
inline constexpr int kSurfaceCount = 17;
const char* surfaceName(Surface surface);

using Rgb = std::array<std::uint8_t, 3>;

// What a triangle is made of.
struct Material {
  Surface surface = Surface::Road;
  // Diffuse reflectance at the LIDAR wavelength, [0, 1]; above 1 for retroreflectors.
  float reflectivity = 0.3f;
  Rgb colour{128, 128, 128};
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  // One entry per triangle.
  std::vector<Surface> surface;
  std::vector<float> reflectivity;
  std::vector<Rgb> colour;

  std::size_t triangleCount() const { return triangles.size(); }
  void append(const TriangleMesh& other);
  // Triangle count per surface class, indexed by Surface.
  std::array<std::size_t, kSurfaceCount> surfaceHistogram() const;
};

// Appends primitives to a mesh. Faces wind counter-clockwise seen from outside.
class MeshBuilder {
 public:
  explicit MeshBuilder(TriangleMesh& mesh) : mesh_(mesh) {}

  std::uint32_t vertex(const Eigen::Vector3f& p);
  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, const Material& m);
  void quad(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d, const Material& m);

  // A box with a rectangular footprint (centre, half sizes, yaw about z) between
  // z0 and z1, its top face of material `top`; no bottom face (nothing looks at it
  // from below).
  void box(const Eigen::Vector2d& centre, const Eigen::Vector2d& half_size, double yaw, double z0, double z1,
           const Material& sides, const Material& top);
  void box(const Eigen::Vector2d& centre, const Eigen::Vector2d& half_size, double yaw, double z0, double z1,
           const Material& m) {
    box(centre, half_size, yaw, z0, z1, m, m);
  }
  // A vertical prism (pole, trunk) with `sides` sides.
  void prism(const Eigen::Vector2d& centre, double radius, int sides, double z0, double z1, const Material& m);
  // An ellipsoid (tree crown) of given radii, tessellated in rings and segments.
  void ellipsoid(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, int segments, int rings,
                 const Material& m);
  // A house roof over a rectangle: two slopes meeting at a ridge along the longer
  // side, closed by two gable triangles.
  void gableRoof(const Eigen::Vector2d& centre, const Eigen::Vector2d& half_size, double yaw, double eave_z,
                 double ridge_height, const Material& wall, const Material& roof);

  // A surface z = height(x, y) + offset over an axis-aligned rectangle, as a grid
  // of cells no larger than max_cell.
  void heightSurface(const Eigen::Vector2d& min, const Eigen::Vector2d& max, double max_cell,
                     const std::function<double(double, double)>& height, double offset, const Material& m);
  // A vertical band from height(p) + bottom to height(p) + top along a straight
  // segment a -> b, following the ground; its face looks to the right of a -> b.
  void groundBand(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double max_step,
                  const std::function<double(double, double)>& height, double bottom, double top, const Material& m);
  // A thin strip lying on the ground (lane marking) along a -> b, lifted by offset.
  void groundStrip(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width, double max_step,
                   const std::function<double(double, double)>& height, double offset, const Material& m);

 private:
  TriangleMesh& mesh_;
};

}  // namespace lidarloc::sim
