#include "pipeline/simulation/raycaster.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>

#include "pipeline/common/error.h"

namespace lidarloc::sim {
namespace {

// Embree reports errors through a callback; the first one is kept and thrown.
struct DeviceErrors {
  std::mutex mutex;
  std::string first;
  static void record(void* user, RTCError code, const char* message) {
    if (code == RTC_ERROR_NONE) return;
    auto* self = static_cast<DeviceErrors*>(user);
    std::lock_guard<std::mutex> lock(self->mutex);
    if (self->first.empty()) self->first = message ? message : "unknown error";
  }
  void check(const char* during) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!first.empty()) throw Error(std::string("Embree failed while ") + during + ": " + first);
  }
};

struct SurfaceTable {
  std::vector<Surface> surface;
  std::vector<float> reflectivity;
};

RTCScene buildScene(RTCDevice device, const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>* end_vertices) {
  RTCScene scene = rtcNewScene(device);
  // Medium quality (the default) builds deterministically, whatever the thread count.
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  const int steps = end_vertices ? 2 : 1;
  rtcSetGeometryTimeStepCount(geometry, steps);
  for (int slot = 0; slot < steps; ++slot) {
    const auto& source = slot == 0 ? mesh.vertices : *end_vertices;
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, slot, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), source.size()));
    if (!v) break;
    for (std::size_t i = 0; i < source.size(); ++i) std::memcpy(v + 3 * i, source[i].data(), 3 * sizeof(float));
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), mesh.triangles.size()));
  if (idx)
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
      std::memcpy(idx + 3 * i, mesh.triangles[i].data(), 3 * sizeof(unsigned));
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(scene);
  return scene;
}

// Embree's geometry normal of a triangle (v0, v1, v2) is (v1 - v0) x (v2 - v0): it
// points outwards for the builders' counter-clockwise faces.
void setNormal(Hit& h, const Eigen::Vector3f& geometry_normal, const Eigen::Vector3f& direction) {
  const float norm = geometry_normal.norm();
  if (!(norm > 0)) return;
  const Eigen::Vector3f n = geometry_normal / norm;
  const float cosine = n.dot(direction);
  h.cos_incidence = std::abs(cosine);
  h.front_facing = cosine <= 0;
  h.normal = cosine <= 0 ? n : Eigen::Vector3f(-n);
}

// The Embree packet types differ only in width; one routine serves them all.
template <int N>
struct Packet;
template <>
struct Packet<4> {
  using RayHit = RTCRayHit4;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect4(v, s, c, r); }
};
template <>
struct Packet<8> {
  using RayHit = RTCRayHit8;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect8(v, s, c, r); }
};
template <>
struct Packet<16> {
  using RayHit = RTCRayHit16;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect16(v, s, c, r); }
};

template <int N>
void castPacket(const Ray* rays, Hit* hits, int count, RTCScene world, const SurfaceTable& world_surfaces,
                RTCScene moving, const SurfaceTable* moving_surfaces) {
  using RayHitN = typename Packet<N>::RayHit;
  const auto intersect = &Packet<N>::intersect;
  alignas(64) int valid[N];
  alignas(64) RayHitN rh;
  bool any = false;
  for (int k = 0; k < N; ++k) {
    valid[k] = k < count && rays[k].active ? -1 : 0;
    any = any || valid[k];
    const Ray& r = rays[k < count ? k : 0];
    rh.ray.org_x[k] = r.origin.x();
    rh.ray.org_y[k] = r.origin.y();
    rh.ray.org_z[k] = r.origin.z();
    rh.ray.dir_x[k] = r.direction.x();
    rh.ray.dir_y[k] = r.direction.y();
    rh.ray.dir_z[k] = r.direction.z();
    rh.ray.tnear[k] = 0.0f;
    rh.ray.tfar[k] = r.max_distance;
    rh.ray.time[k] = r.time;
    rh.ray.mask[k] = 0xffffffffu;
    rh.ray.id[k] = static_cast<unsigned>(k);
    rh.ray.flags[k] = 0;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  for (int k = 0; k < count; ++k) hits[k] = Hit{};
  if (!any) return;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  intersect(valid, world, &context, &rh);
  unsigned world_prim[N];
  for (int k = 0; k < N; ++k) world_prim[k] = rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID ? ~0u : rh.hit.primID[k];
  bool from_moving[N] = {};
  if (moving) {
    // The ray keeps its shortened tfar: only moving objects in front of the world hit count.
    for (int k = 0; k < N; ++k) rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    intersect(valid, moving, &context, &rh);
    for (int k = 0; k < N; ++k) from_moving[k] = rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
  }
  for (int k = 0; k < count; ++k) {
    if (!valid[k]) continue;
    const bool moved = from_moving[k];
    if (!moved && world_prim[k] == ~0u) continue;
    // Embree leaves the hit data of the world hit in place when the moving scene is missed.
    const SurfaceTable& table = moved ? *moving_surfaces : world_surfaces;
    const unsigned prim = moved ? rh.hit.primID[k] : world_prim[k];
    Hit& h = hits[k];
    h.distance = rh.ray.tfar[k];
    setNormal(h, Eigen::Vector3f(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]), rays[k].direction);
    h.surface = table.surface[prim];
    h.reflectivity = table.reflectivity[prim];
    h.triangle = prim;
    h.moving = moved;
  }
}

void castSingle(const Ray& r, Hit& h, RTCScene world, const SurfaceTable& world_surfaces, RTCScene moving,
                const SurfaceTable* moving_surfaces) {
  h = Hit{};
  if (!r.active) return;
  RTCRayHit rh;
  rh.ray.org_x = r.origin.x();
  rh.ray.org_y = r.origin.y();
  rh.ray.org_z = r.origin.z();
  rh.ray.dir_x = r.direction.x();
  rh.ray.dir_y = r.direction.y();
  rh.ray.dir_z = r.direction.z();
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = r.max_distance;
  rh.ray.time = r.time;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  rtcIntersect1(world, &context, &rh);
  const SurfaceTable* table = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? nullptr : &world_surfaces;
  unsigned prim = rh.hit.primID;
  Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  if (moving) {
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(moving, &context, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      table = moving_surfaces;
      prim = rh.hit.primID;
      n = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    }
  }
  if (!table) return;
  h.distance = rh.ray.tfar;
  setNormal(h, n, r.direction);
  h.surface = table->surface[prim];
  h.reflectivity = table->reflectivity[prim];
  h.triangle = prim;
  h.moving = table == moving_surfaces;
}

// The closest point of triangle abc to p: its projection onto the plane when that
// falls inside the triangle, else the closest point of the nearest edge.
Eigen::Vector3f closestOfTriangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                  const Eigen::Vector3f& c) {
  const Eigen::Vector3f n = (b - a).cross(c - a);
  const float area2 = n.squaredNorm();
  if (area2 > 0) {
    const Eigen::Vector3f q = p - n * (n.dot(p - a) / area2);
    // Barycentric weights from the sub-triangles' signed areas along n.
    const float u = n.dot((c - b).cross(q - b)) / area2, v = n.dot((a - c).cross(q - c)) / area2;
    if (u >= 0 && v >= 0 && u + v <= 1) return q;
  }
  auto onSegment = [&](const Eigen::Vector3f& s, const Eigen::Vector3f& e) {
    const Eigen::Vector3f d = e - s;
    const float length2 = d.squaredNorm();
    const float t = length2 > 0 ? std::clamp(d.dot(p - s) / length2, 0.0f, 1.0f) : 0.0f;
    return Eigen::Vector3f(s + t * d);
  };
  Eigen::Vector3f best = onSegment(a, b);
  for (const Eigen::Vector3f& candidate : {onSegment(b, c), onSegment(c, a)})
    if ((candidate - p).squaredNorm() < (best - p).squaredNorm()) best = candidate;
  return best;
}

struct ClosestPointQuery {
  const float* vertices;
  const unsigned* indices;
  Eigen::Vector3f p;
  SurfacePoint best;
};

bool closestPointOfPrimitive(RTCPointQueryFunctionArguments* args) {
  auto* query = static_cast<ClosestPointQuery*>(args->userPtr);
  const unsigned* t = query->indices + 3 * std::size_t{args->primID};
  auto vertex = [&](unsigned v) {
    return Eigen::Vector3f(Eigen::Map<const Eigen::Vector3f>(query->vertices + 3 * std::size_t{v}));
  };
  const Eigen::Vector3f q = closestOfTriangle(query->p, vertex(t[0]), vertex(t[1]), vertex(t[2]));
  const float distance = (q - query->p).norm();
  if (!(distance < args->query->radius)) return false;
  args->query->radius = distance;  // only nearer primitives are visited from here on
  query->best = {distance, q, args->primID};
  return true;
}

}  // namespace

struct RayCaster::Impl {
  DeviceErrors errors;
  RTCDevice device = nullptr;
  RTCScene world = nullptr;
  SurfaceTable surfaces;
  // The world's buffers in Embree, for point queries.
  const float* vertices = nullptr;
  const unsigned* indices = nullptr;
};

struct RayCaster::Moving::Impl {
  RTCScene scene = nullptr;
  SurfaceTable surfaces;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
  }
};

RayCaster::Moving::~Moving() = default;

RayCaster::RayCaster(const TriangleMesh& world) : impl_(std::make_unique<Impl>()) {
  if (world.triangles.empty()) throw Error("cannot ray-cast an empty world (no triangles)");
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device)
    throw Error("cannot create an Embree device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(impl_->device, &DeviceErrors::record, &impl_->errors);
  impl_->world = buildScene(impl_->device, world, nullptr);
  impl_->surfaces = {world.surface, world.reflectivity};
  RTCGeometry geometry = rtcGetGeometry(impl_->world, 0);
  impl_->vertices = static_cast<const float*>(rtcGetGeometryBufferData(geometry, RTC_BUFFER_TYPE_VERTEX, 0));
  impl_->indices = static_cast<const unsigned*>(rtcGetGeometryBufferData(geometry, RTC_BUFFER_TYPE_INDEX, 0));
  impl_->errors.check("building the world's BVH");
}

SurfacePoint RayCaster::closestPoint(const Eigen::Vector3f& p, float max_distance) const {
  ClosestPointQuery query{impl_->vertices, impl_->indices, p, {}};
  RTCPointQuery point;
  point.x = p.x();
  point.y = p.y();
  point.z = p.z();
  point.time = 0;
  point.radius = max_distance;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->world, &point, &context, closestPointOfPrimitive, &query);
  return query.best;
}

RayCaster::~RayCaster() {
  if (impl_->world) rtcReleaseScene(impl_->world);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

std::unique_ptr<RayCaster::Moving> RayCaster::moving(const TriangleMesh& mesh,
                                                     const std::vector<Eigen::Vector3f>& end_vertices) const {
  if (end_vertices.size() != mesh.vertices.size())
    throw Error("moving objects: " + std::to_string(end_vertices.size()) + " end vertices for " +
                std::to_string(mesh.vertices.size()) + " start vertices");
  std::unique_ptr<Moving> m(new Moving());
  m->impl_ = std::make_unique<Moving::Impl>();
  if (mesh.triangles.empty()) return m;
  m->impl_->scene = buildScene(impl_->device, mesh, &end_vertices);
  m->impl_->surfaces = {mesh.surface, mesh.reflectivity};
  impl_->errors.check("building the moving objects' BVH");
  return m;
}

void RayCaster::intersect(const Ray* rays, Hit* hits, std::size_t count, const Moving* moving, int width) const {
  if (width != 1 && width != 4 && width != 8 && width != 16)
    throw Error("packet width must be 1, 4, 8 or 16, not " + std::to_string(width));
  RTCScene moving_scene = moving ? moving->impl_->scene : nullptr;
  const SurfaceTable* moving_surfaces = moving ? &moving->impl_->surfaces : nullptr;
  const SurfaceTable& surfaces = impl_->surfaces;
  for (std::size_t i = 0; i < count; i += width) {
    const int n = static_cast<int>(std::min<std::size_t>(width, count - i));
    switch (width) {
      case 16:
        castPacket<16>(rays + i, hits + i, n, impl_->world, surfaces, moving_scene, moving_surfaces);
        break;
      case 8:
        castPacket<8>(rays + i, hits + i, n, impl_->world, surfaces, moving_scene, moving_surfaces);
        break;
      case 4:
        castPacket<4>(rays + i, hits + i, n, impl_->world, surfaces, moving_scene, moving_surfaces);
        break;
      case 1:
        castSingle(rays[i], hits[i], impl_->world, surfaces, moving_scene, moving_surfaces);
        break;
    }
  }
}

}  // namespace lidarloc::sim
