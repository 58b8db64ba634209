#pragma once
// Ray casting against the town with Embree 3 (kept out of this header). The static
// world is one scene built once; moving objects get a small motion-blurred scene per
// interval, intersected after the static one with the ray shortened to its hit.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "pipeline/simulation/mesh.h"

namespace lidarloc::sim {

struct Ray {
  Eigen::Vector3f origin;
  Eigen::Vector3f direction;  // unit length
  float max_distance = 0;
  float time = 0;      // in [0, 1] across the moving objects' interval
  bool active = true;  // inactive rays are not cast (they get no hit)
};

struct Hit {
  float distance = std::numeric_limits<float>::infinity();
  float cos_incidence = 0;                           // |cos| of the angle between the ray and the surface normal
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // unit surface normal on the side the ray came from
  bool front_facing = true;  // the ray hit the outside (triangles wind counter-clockwise seen from outside)
  float reflectivity = 0;
  Surface surface = Surface::Road;
  std::uint32_t triangle = 0;  // index into the world mesh, or into the moving mesh when `moving`
  bool moving = false;
  bool valid() const { return distance < std::numeric_limits<float>::infinity(); }
};

// The point of the static world closest to a query point.
struct SurfacePoint {
  float distance = std::numeric_limits<float>::infinity();  // none within the query's reach
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  std::uint32_t triangle = 0;  // index into the world mesh
  bool valid() const { return distance < std::numeric_limits<float>::infinity(); }
};

class RayCaster {
 public:
  explicit RayCaster(const TriangleMesh& world);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  // Moving objects over one interval: `mesh` at its start, the same triangles with
  // `end_vertices` at its end, linearly in between (by the rays' time).
  class Moving {
   public:
    ~Moving();
    Moving(const Moving&) = delete;
    Moving& operator=(const Moving&) = delete;

   private:
    friend class RayCaster;
    Moving() = default;
    struct Impl;
    std::unique_ptr<Impl> impl_;
  };
  std::unique_ptr<Moving> moving(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& end_vertices) const;

  // Casts `count` rays; thread-safe. Rays go to Embree in packets of `packet_width`
  // (1, 4, 8 or 16) consecutive rays, so a given ray array always gives the same hits.
  void intersect(const Ray* rays, Hit* hits, std::size_t count, const Moving* moving = nullptr,
                 int packet_width = 16) const;

  // The closest point of the static world to p, if one lies within max_distance
  // (Embree's point query through the same BVH); thread-safe.
  SurfacePoint closestPoint(const Eigen::Vector3f& p, float max_distance) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarloc::sim
