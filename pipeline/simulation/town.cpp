#include "pipeline/simulation/town.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "pipeline/common/assets.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/simulation/random.h"
#include "pipeline/simulation/town_spec.h"
#include "pipeline/simulation/vehicles.h"

namespace lidarloc::sim {
namespace fs = std::filesystem;
using Json = nlohmann::json;
using Eigen::Vector2d;

namespace {

constexpr double kCrosswalkDepth = 4.0;
// The grid of every facade: window bays and storeys, m.
constexpr double kBay = 2.6, kStorey = 3.2;
// Sign sheeting and licence plates send the light back to the sensor: far brighter
// than any diffuse surface, so the sensor's intensity saturates on them.
constexpr float kRetroreflector = 4.0f;
// Variance lost by smoothstep-interpolating unit lattice values, per axis: the RMS of
// the interpolated field is this factor squared (see valueNoise).
constexpr double kSmoothstepRms = 0.7429;

// A value of unit variance for an integer lattice point: uniform, which is cheaper than
// a normal and smooths into one anyway; one SplitMix64 round of the mixed coordinates
// (this runs for most returns of a sweep).
double latticeValue(std::uint64_t seed, double i, double j, std::uint64_t stream) {
  const auto a = static_cast<std::uint64_t>(static_cast<std::int64_t>(i)),
             b = static_cast<std::uint64_t>(static_cast<std::int64_t>(j));
  const std::uint64_t key = seed ^ (a * 0x9e3779b97f4a7c15ULL) ^ (b * 0xc2b2ae3d27d4eb4fULL) ^ (stream << 56);
  return std::sqrt(3.0) * (2 * unitFromBits(splitmix64(key)) - 1);
}

// A smooth random field of unit RMS with features about `cell` metres across: lattice
// values, smoothstep-interpolated.
double valueNoise(std::uint64_t seed, double x, double y, double cell) {
  const double fx = std::floor(x / cell), fy = std::floor(y / cell);
  const double tx = x / cell - fx, ty = y / cell - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double bottom = latticeValue(seed, fx, fy, 1) * (1 - sx) + latticeValue(seed, fx + 1, fy, 1) * sx;
  const double top = latticeValue(seed, fx, fy + 1, 1) * (1 - sx) + latticeValue(seed, fx + 1, fy + 1, 1) * sx;
  return (bottom * (1 - sy) + top * sy) / (kSmoothstepRms * kSmoothstepRms);
}

std::uint64_t fnv1a(const std::string& bytes) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ULL;
  return h;
}

// Axis-aligned rectangle.
struct Rect {
  double x0, y0, x1, y1;
  double width() const { return x1 - x0; }
  double depth() const { return y1 - y0; }
  Vector2d centre() const { return {0.5 * (x0 + x1), 0.5 * (y0 + y1)}; }
  Rect shrunk(double d) const { return {x0 + d, y0 + d, x1 - d, y1 - d}; }
  bool contains(const Vector2d& p, double margin = 0) const {
    return p.x() >= x0 - margin && p.x() <= x1 + margin && p.y() >= y0 - margin && p.y() <= y1 + margin;
  }
};

// A block between roads, curb to curb. Its sides, counter-clockwise: south, east,
// north, west; a side faces a road unless it is on the town boundary.
struct Block {
  Rect rect;
  const RoadLine* road[4] = {nullptr, nullptr, nullptr, nullptr};
};

struct Side {
  Vector2d a, b;     // counter-clockwise along the block
  Vector2d dir;      // a -> b
  Vector2d outward;  // towards the road
  double length;
};

Side blockSide(const Rect& r, int side) {
  const Vector2d corners[4] = {{r.x0, r.y0}, {r.x1, r.y0}, {r.x1, r.y1}, {r.x0, r.y1}};
  Side s;
  s.a = corners[side];
  s.b = corners[(side + 1) % 4];
  s.length = (s.b - s.a).norm();
  s.dir = (s.b - s.a) / s.length;
  s.outward = {s.dir.y(), -s.dir.x()};
  return s;
}

Material varied(Rng& rng, Surface surface, float reflectivity, Rgb colour, double spread = 0.1) {
  const double f = 1.0 + rng.uniform(-spread, spread);
  Rgb c = colour;
  for (auto& channel : c) channel = static_cast<std::uint8_t>(std::clamp(channel * f, 0.0, 255.0));
  return {surface, static_cast<float>(std::clamp(reflectivity * f, 0.01, 1.0)), c};
}

}  // namespace

class TownGenerator {
 public:
  // Clutter draws from its own stream, so that the ideal town (without it) is the
  // same town otherwise.
  TownGenerator(Town& town, const TownSpec& spec)
      : town_(town), spec_(spec), rng_(spec.layout_seed, 0x70776e), clutter_rng_(spec.layout_seed, 0x636c74) {}

  void generate() {
    layoutRoads();
    layoutBlocks();
    ground();
    for (const Block& block : blocks_) buildBlock(block);
    if (spec_.lane_markings) markings();
  }

 private:
  std::function<double(double, double)> heightFn() const {
    return [this](double x, double y) { return town_.groundHeight(x, y); };
  }

  RoadLine roadLine(int index) const {
    RoadLine line;
    const bool arterial = spec_.arterial_every > 0 && index % spec_.arterial_every == spec_.arterial_every / 2;
    line.lanes_per_direction = arterial ? spec_.arterial_lanes_per_direction : spec_.lanes_per_direction;
    line.median_width = arterial ? spec_.arterial_median_width : spec_.median_width;
    line.lane_width = spec_.lane_width;
    line.parking_width = spec_.parking_width;
    return line;
  }

  void layoutRoads() {
    auto lines = [&](int count, const Range& block_size, std::vector<RoadLine>& out) {
      for (int i = 0; i <= count; ++i) {
        RoadLine line = roadLine(i);
        line.coordinate =
            i == 0 ? 0.0 : out.back().coordinate + out.back().halfWidth() + block_size.draw(rng_) + line.halfWidth();
        out.push_back(line);
      }
    };
    RoadGrid& grid = town_.roads_;
    lines(spec_.columns, spec_.block_size_x, grid.columns);
    lines(spec_.rows, spec_.block_size_y, grid.rows);
    grid.stop_line_setback = 1.2 + (spec_.crosswalks ? kCrosswalkDepth : 0.0);
    const Vector2d lo(grid.columns.front().coordinate - grid.columns.front().halfWidth() - spec_.margin,
                      grid.rows.front().coordinate - grid.rows.front().halfWidth() - spec_.margin);
    const Vector2d hi(grid.columns.back().coordinate + grid.columns.back().halfWidth() + spec_.margin,
                      grid.rows.back().coordinate + grid.rows.back().halfWidth() + spec_.margin);
    town_.bounds_ = Eigen::AlignedBox2d(lo, hi);
    const Vector2d extent(grid.columns.back().coordinate, grid.rows.back().coordinate);
    for (const auto& h : spec_.hills)
      town_.hills_.push_back({h.centre_fraction.cwiseProduct(extent), h.sigma, h.height});
  }

  void layoutBlocks() {
    // Block edges along one axis: boundary, then the curbs of each road, then boundary.
    auto edges = [](const std::vector<RoadLine>& lines, double lo, double hi) {
      std::vector<std::pair<double, double>> spans;
      double start = lo;
      for (const RoadLine& l : lines) {
        spans.push_back({start, l.coordinate - l.halfWidth()});
        start = l.coordinate + l.halfWidth();
      }
      spans.push_back({start, hi});
      return spans;
    };
    const RoadGrid& grid = town_.roads_;
    const auto xs = edges(grid.columns, town_.bounds_.min().x(), town_.bounds_.max().x());
    const auto ys = edges(grid.rows, town_.bounds_.min().y(), town_.bounds_.max().y());
    for (std::size_t j = 0; j < ys.size(); ++j)
      for (std::size_t i = 0; i < xs.size(); ++i) {
        Block b;
        b.rect = {xs[i].first, ys[j].first, xs[i].second, ys[j].second};
        if (j > 0) b.road[0] = &grid.rows[j - 1];
        if (i < grid.columns.size()) b.road[1] = &grid.columns[i];
        if (j < grid.rows.size()) b.road[2] = &grid.rows[j];
        if (i > 0) b.road[3] = &grid.columns[i - 1];
        blocks_.push_back(b);
      }
    x_spans_ = xs;
    y_spans_ = ys;
  }

  // The road surface: a heightfield over the town, without the cells hidden under blocks.
  void ground() {
    const Material asphalt{Surface::Road, 0.25f, {72, 72, 76}};  // aged asphalt at 905 nm
    const Eigen::AlignedBox2d& b = town_.bounds_;
    const int nx = static_cast<int>(std::ceil(b.sizes().x() / spec_.ground_cell));
    const int ny = static_cast<int>(std::ceil(b.sizes().y() / spec_.ground_cell));
    TriangleMesh& mesh = town_.mesh_;
    MeshBuilder builder(mesh);
    const auto first = static_cast<std::uint32_t>(mesh.vertices.size());
    auto coord = [&](int i, int j) {
      return Vector2d(b.min().x() + b.sizes().x() * i / nx, b.min().y() + b.sizes().y() * j / ny);
    };
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        const Vector2d p = coord(i, j);
        builder.vertex(Eigen::Vector3f(p.x(), p.y(), town_.groundHeight(p.x(), p.y())));
      }
    auto inside = [](const std::vector<std::pair<double, double>>& spans, double lo, double hi) {
      constexpr double kOverlap = 0.3;  // keep road under the curb's edge
      for (const auto& s : spans)
        if (lo >= s.first + kOverlap && hi <= s.second - kOverlap) return true;
      return false;
    };
    auto id = [&](int i, int j) { return first + static_cast<std::uint32_t>(j * (nx + 1) + i); };
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vector2d lo = coord(i, j), hi = coord(i + 1, j + 1);
        if (inside(x_spans_, lo.x(), hi.x()) && inside(y_spans_, lo.y(), hi.y())) continue;
        builder.quad(id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1), asphalt);
      }
  }

  void buildBlock(const Block& block) {
    MeshBuilder b(town_.mesh_);
    const auto h = heightFn();
    const double curb = spec_.curb_height;
    const Rect& r = block.rect;
    const Material sidewalk = varied(rng_, Surface::Sidewalk, 0.35f, {178, 175, 168}, 0.05);
    const Material curb_stone{Surface::Curb, 0.40f, {200, 200, 195}};
    const double w = std::min(spec_.sidewalk_width, 0.5 * std::min(r.width(), r.depth()) - 1.0);
    const Rect inner = r.shrunk(w);
    // Sidewalk band: south and north strips full width, east and west between them.
    b.heightSurface({r.x0, r.y0}, {r.x1, inner.y0}, 4, h, curb, sidewalk);
    b.heightSurface({r.x0, inner.y1}, {r.x1, r.y1}, 4, h, curb, sidewalk);
    b.heightSurface({r.x0, inner.y0}, {inner.x0, inner.y1}, 4, h, curb, sidewalk);
    b.heightSurface({inner.x1, inner.y0}, {r.x1, inner.y1}, 4, h, curb, sidewalk);
    const Material inner_ground = spec_.block_ground == "grass" ? varied(rng_, Surface::Grass, 0.45f, {92, 140, 70})
                                                                : varied(rng_, Surface::Plaza, 0.30f, {165, 155, 142});
    b.heightSurface({inner.x0, inner.y0}, {inner.x1, inner.y1}, 4, h, curb, inner_ground);
    for (int side = 0; side < 4; ++side) {
      const Side s = blockSide(r, side);
      b.groundBand(s.a, s.b, 4, h, -0.1, curb, curb_stone);
    }

    std::vector<Rect> footprints;
    buildings(inner, footprints);
    if (spec_.hedge_rate > 0) hedges(inner);
    streetFurniture(block, w);
    if (spec_.yard_tree_density > 0) yardTrees(inner, footprints);
    parkedCars(block);
  }

  void splitLots(const Rect& r, std::vector<Rect>& lots) {
    const double target = spec_.lot_size.draw(rng_);
    const bool along_x = r.width() >= r.depth();
    const double longest = along_x ? r.width() : r.depth();
    if (longest <= target || longest < 2 * spec_.lot_size.min) {
      lots.push_back(r);
      return;
    }
    const double f = rng_.uniform(0.35, 0.65);
    if (along_x) {
      const double x = r.x0 + f * r.width();
      splitLots({r.x0, r.y0, x, r.y1}, lots);
      splitLots({x, r.y0, r.x1, r.y1}, lots);
    } else {
      const double y = r.y0 + f * r.depth();
      splitLots({r.x0, r.y0, r.x1, y}, lots);
      splitLots({r.x0, y, r.x1, r.y1}, lots);
    }
  }

  Material wallMaterial() {
    struct Facade {
      Rgb colour;
      float reflectivity;
    };
    static const Facade facades[] = {
        {{150, 72, 52}, 0.38f},    // brick
        {{172, 170, 164}, 0.45f},  // concrete
        {{88, 118, 148}, 0.12f},   // glass curtain wall: weak diffuse return
        {{222, 212, 192}, 0.58f},  // plaster
        {{198, 168, 120}, 0.48f},  // sandstone
        {{110, 110, 118}, 0.25f},  // dark cladding
    };
    const Facade& f = facades[rng_.below(6)];
    return varied(rng_, Surface::BuildingWall, f.reflectivity, f.colour);
  }

  Material roofMaterial(bool pitched) {
    if (pitched) {
      static const Rgb tiles[] = {{158, 62, 42}, {72, 76, 86}, {110, 80, 60}};
      return varied(rng_, Surface::Roof, 0.28f, tiles[rng_.below(3)]);
    }
    return varied(rng_, Surface::Roof, 0.16f, {92, 92, 96}, 0.2);
  }

  double buildingHeight(const Vector2d& centre) {
    const Range& hr = spec_.building_height;
    const double log_uniform = hr.min * std::pow(hr.max / hr.min, rng_.uniform());
    const Eigen::AlignedBox2d& b = town_.bounds_;
    const double r = std::min(1.0, (centre - b.center()).norm() / (0.5 * b.sizes().norm()));
    return hr.min + (log_uniform - hr.min) * (1.0 - spec_.height_falloff * r);
  }

  // Lowest and highest ground under a rectangle (corners and centre).
  std::pair<double, double> groundSpan(const Rect& r) const {
    double lo = 1e9, hi = -1e9;
    for (const Vector2d& p :
         {Vector2d(r.x0, r.y0), Vector2d(r.x1, r.y0), Vector2d(r.x1, r.y1), Vector2d(r.x0, r.y1), r.centre()}) {
      const double z = town_.groundHeight(p.x(), p.y());
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
    return {lo + spec_.curb_height, hi + spec_.curb_height};
  }

  void boxOn(const Rect& r, double height, const Material& wall, const Material& roof) {
    const auto [lo, hi] = groundSpan(r);
    MeshBuilder(town_.mesh_).box(r.centre(), {0.5 * r.width(), 0.5 * r.depth()}, 0, lo - 0.5, hi + height, wall, roof);
  }

  void buildings(const Rect& inner, std::vector<Rect>& footprints) {
    if (inner.width() < 6 || inner.depth() < 6) return;
    std::vector<Rect> lots;
    splitLots(inner, lots);
    for (const Rect& lot : lots) {
      if (rng_.chance(spec_.empty_lot_rate)) continue;
      const Rect avail = lot.shrunk(spec_.setback.draw(rng_));
      if (avail.width() < 4 || avail.depth() < 4) continue;
      // No slivers: a building is at least 6 m wide where the lot allows.
      const double fw = std::max(spec_.footprint_fill.draw(rng_) * avail.width(), std::min(avail.width(), 6.0));
      const double fd = std::max(spec_.footprint_fill.draw(rng_) * avail.depth(), std::min(avail.depth(), 6.0));
      const double ox = rng_.uniform(0, avail.width() - fw), oy = rng_.uniform(0, avail.depth() - fd);
      const Rect fp{avail.x0 + ox, avail.y0 + oy, avail.x0 + ox + fw, avail.y0 + oy + fd};
      footprints.push_back(fp);
      const double height = buildingHeight(fp.centre());
      const Material wall = wallMaterial();
      const double shortest = std::min(fp.width(), fp.depth());
      if (rng_.chance(spec_.gable_roof_rate)) {
        const Material roof = roofMaterial(true);
        boxOn(fp, height, wall, roof);
        const double eave = groundSpan(fp).second + height;
        MeshBuilder(town_.mesh_)
            .gableRoof(fp.centre(), {0.5 * fp.width() + 0.3, 0.5 * fp.depth() + 0.3}, 0, eave, 0.3 * shortest, wall,
                       roof);
      } else if (shortest >= 20 && rng_.chance(spec_.podium_rate)) {
        const double podium = rng_.uniform(4, 9);
        boxOn(fp, podium, wall, roofMaterial(false));
        const Rect tower = fp.shrunk(rng_.uniform(2, std::min(6.0, 0.5 * shortest - 4)));
        boxOn(tower, std::max(height, podium + 6), wallMaterial(), roofMaterial(false));
      } else if (shortest >= 14 && rng_.chance(spec_.l_shape_rate)) {
        // Two wings: one along the whole width, one along part of the depth.
        const double split = fp.y0 + rng_.uniform(0.4, 0.6) * fp.depth();
        const bool wing_east = rng_.chance(0.5);
        const double wing_w = rng_.uniform(0.35, 0.6) * fp.width();
        boxOn({fp.x0, fp.y0, fp.x1, split}, height, wall, roofMaterial(false));
        const Rect wing =
            wing_east ? Rect{fp.x1 - wing_w, split, fp.x1, fp.y1} : Rect{fp.x0, split, fp.x0 + wing_w, fp.y1};
        boxOn(wing, height * rng_.uniform(0.5, 0.9), wall, roofMaterial(false));
      } else {
        boxOn(fp, height, wall, roofMaterial(false));
        balconies(fp, height);
      }
    }
  }

  // Balconies on some facades of a building of three storeys or more: a slab and a
  // railing in every other window bay of each storey above the ground one, 2 m wide
  // and 1.2 m deep.
  void balconies(const Rect& footprint, double height) {
    const double rate = town_.surface_models_.balcony_rate;
    if (rate <= 0 || height < 3 * kStorey) return;
    MeshBuilder b(town_.mesh_);
    for (int side = 0; side < 4; ++side) {
      if (!clutter_rng_.chance(rate)) continue;
      const Material concrete = varied(clutter_rng_, Surface::Balcony, 0.4f, {175, 172, 165});
      const Side s = blockSide(footprint, side);
      const double yaw = std::atan2(s.dir.y(), s.dir.x());
      // Window bays are centred at multiples of kBay plus half a bay along the facade
      // (Town::surfaceDetail): start at the first whole bay from the corner.
      const double offset = s.dir.dot(s.a);
      for (double bay = std::ceil((offset + 1.0) / kBay); (bay + 0.5) * kBay - offset + 1.0 < s.length; bay += 2) {
        const Vector2d along = s.a + s.dir * ((bay + 0.5) * kBay - offset);
        const double floor = town_.groundHeight(along.x(), along.y()) + spec_.curb_height;
        for (int storey = 1; (storey + 1) * kStorey <= height; ++storey) {
          const double z = floor + storey * kStorey;
          b.box(along + s.outward * 0.6, {1.0, 0.6}, yaw, z - 0.15, z, concrete);
          b.box(along + s.outward * 1.175, {1.0, 0.025}, yaw, z, z + 1.0, concrete);
        }
      }
    }
  }

  // Low hedges along the inside of the sidewalk, in short pieces that follow the ground.
  void hedges(const Rect& inner) {
    MeshBuilder b(town_.mesh_);
    const Rect line = inner.shrunk(0.5);
    if (line.width() < 4 || line.depth() < 4) return;
    for (int side = 0; side < 4; ++side) {
      const Side s = blockSide(line, side);
      double along = rng_.uniform(0, 3);
      while (along < s.length - 1) {
        const double len = std::min(rng_.uniform(6, 16), s.length - along);
        if (rng_.chance(spec_.hedge_rate)) {
          const Material green = varied(rng_, Surface::Hedge, 0.5f, {52, 102, 46});
          const double height = spec_.hedge_height.draw(rng_);
          const int pieces = std::max(1, static_cast<int>(std::ceil(len / 3.0)));
          for (int k = 0; k < pieces; ++k) {
            const Vector2d c = s.a + s.dir * (along + (k + 0.5) * len / pieces);
            const double z = town_.groundHeight(c.x(), c.y()) + spec_.curb_height;
            b.box(c, {0.5 * len / pieces, 0.4}, std::atan2(s.dir.y(), s.dir.x()), z - 0.3, z + height, green);
          }
        } else if (clutter_rng_.chance(town_.surface_models_.fence_rate)) {
          fence(s.a + s.dir * along, s.dir, len);
        }
        along += len + rng_.uniform(2.5, 5);
      }
    }
  }

  // A garden fence of 2 m panels between posts, with gaps, following the ground.
  void fence(const Vector2d& start, const Vector2d& dir, double length) {
    MeshBuilder b(town_.mesh_);
    const Material wood = varied(clutter_rng_, Surface::StreetFurniture, 0.35f, {150, 120, 90}, 0.2);
    const double height = clutter_rng_.uniform(0.9, 1.4), yaw = std::atan2(dir.y(), dir.x());
    for (double along = 0; along + 0.5 < length; along += 2.1) {
      const double panel = std::min(2.0, length - along);
      const Vector2d c = start + dir * (along + 0.5 * panel);
      const double z = town_.groundHeight(c.x(), c.y()) + spec_.curb_height;
      b.box(c, {0.5 * panel, 0.025}, yaw, z - 0.1, z + height, wood);
      const Vector2d post = start + dir * along;
      b.box(post, {0.05, 0.05}, yaw, z - 0.1, z + height + 0.1, wood);
    }
  }

  // Bins, benches, bollards and signs along a sidewalk, clear of the corners.
  void clutter(const Side& s, double sidewalk) {
    MeshBuilder b(town_.mesh_);
    const double spacing = town_.surface_models_.clutter_spacing;
    const double yaw = std::atan2(s.dir.y(), s.dir.x());
    for (double along = 6 + clutter_rng_.uniform(0, spacing); along < s.length - 6;
         along += spacing * clutter_rng_.uniform(0.6, 1.4)) {
      const double kind = clutter_rng_.uniform();
      const Vector2d kerb = s.a + s.dir * along - s.outward * 0.6;
      const double z = town_.groundHeight(kerb.x(), kerb.y()) + spec_.curb_height;
      if (kind < 0.35) {
        const Material bin = varied(clutter_rng_, Surface::StreetFurniture, 0.15f, {40, 70, 50}, 0.5);
        b.box(kerb, {0.3, 0.3}, yaw, z - 0.05, z + 1.0, bin);
      } else if (kind < 0.55) {
        const Material steel{Surface::StreetFurniture, 0.45f, {120, 120, 125}};
        for (int k = -1; k <= 1; ++k) b.prism(kerb + s.dir * (1.2 * k), 0.08, 6, z - 0.05, z + 0.9, steel);
      } else if (kind < 0.75 && sidewalk >= 2.0) {
        const Material wood = varied(clutter_rng_, Surface::StreetFurniture, 0.3f, {130, 100, 70}, 0.2);
        const Vector2d seat = s.a + s.dir * along - s.outward * std::min(1.6, sidewalk - 0.5);
        const double zs = town_.groundHeight(seat.x(), seat.y()) + spec_.curb_height;
        b.box(seat, {0.9, 0.25}, yaw, zs + 0.4, zs + 0.48, wood);
        b.box(seat - s.outward * 0.25, {0.9, 0.04}, yaw, zs + 0.48, zs + 0.9, wood);
        for (int k : {-1, 1}) b.box(seat + s.dir * (0.75 * k), {0.04, 0.22}, yaw, zs - 0.05, zs + 0.4, wood);
      } else {
        const Material metal{Surface::Pole, 0.45f, {112, 112, 118}};
        const Material sheeting{Surface::Sign, kRetroreflector, {200, 30, 30}};
        b.prism(kerb, 0.04, 6, z - 0.1, z + 2.2, metal);
        // The plate faces the road, just in front of its post.
        b.box(kerb + s.outward * 0.06, {0.35, 0.015}, yaw, z + 2.2, z + 2.9, sheeting);
      }
    }
  }

  void tree(const Vector2d& p) {
    MeshBuilder b(town_.mesh_);
    const double z = town_.groundHeight(p.x(), p.y()) + spec_.curb_height;
    const double height = spec_.tree_height.draw(rng_);
    const double trunk = 0.35 * height;
    const double crown_r = spec_.crown_radius.draw(rng_);
    const double crown_h = 0.5 * (height - trunk);
    b.prism(p, rng_.uniform(0.12, 0.22), 6, z - 0.2, z + trunk + 0.5 * crown_h,
            varied(rng_, Surface::TreeTrunk, 0.30f, {102, 76, 52}));
    b.ellipsoid({p.x(), p.y(), z + trunk + crown_h}, {crown_r, crown_r * rng_.uniform(0.85, 1.15), crown_h}, 8, 5,
                varied(rng_, Surface::TreeCrown, 0.55f, {62, 118, 52}, 0.2));
  }

  void streetFurniture(const Block& block, double sidewalk) {
    MeshBuilder b(town_.mesh_);
    const Material metal{Surface::Pole, 0.50f, {112, 112, 118}};
    for (int side = 0; side < 4; ++side) {
      if (!block.road[side]) continue;
      const Side s = blockSide(block.rect, side);
      const double yaw_out = std::atan2(s.outward.y(), s.outward.x());
      // Street lights near the curb, the arm over the road.
      std::vector<double> pole_positions;
      for (double along = 0.5 * spec_.pole_spacing; along < s.length - 3; along += spec_.pole_spacing) {
        if (along < 3) continue;
        pole_positions.push_back(along);
        const Vector2d p = s.a + s.dir * along - s.outward * 0.5;
        const double z = town_.groundHeight(p.x(), p.y()) + spec_.curb_height;
        const double height = spec_.pole_height.draw(rng_);
        b.prism(p, 0.12, 8, z - 0.2, z + height, metal);
        b.box(p + s.outward * 0.9, {0.9, 0.08}, yaw_out, z + height - 0.25, z + height - 0.05, metal);
      }
      // Street trees further in, away from poles and corners.
      if (sidewalk >= 2.0)
        for (double along = 0.5 * spec_.street_tree_spacing; along < s.length - 5; along += spec_.street_tree_spacing) {
          if (along < 5 || !rng_.chance(spec_.street_tree_rate)) continue;
          const bool near_pole = std::any_of(pole_positions.begin(), pole_positions.end(),
                                             [&](double p) { return std::abs(p - along) < 2.0; });
          if (!near_pole) tree(s.a + s.dir * along - s.outward * std::min(1.2, 0.5 * sidewalk));
        }
      if (town_.surface_models_.clutter_spacing > 0) clutter(s, sidewalk);
      // A signal pole at each corner between two roads.
      if (spec_.corner_signals && block.road[(side + 3) % 4]) {
        const Side prev = blockSide(block.rect, (side + 3) % 4);
        const Vector2d p = s.a - s.outward * 0.7 + prev.outward * -0.7;
        const double z = town_.groundHeight(p.x(), p.y()) + spec_.curb_height;
        b.prism(p, 0.1, 8, z - 0.2, z + 3.6, metal);
        b.box(p, {0.18, 0.18}, yaw_out, z + 3.6, z + 4.6, {Surface::Pole, 0.2f, {30, 30, 30}});
      }
    }
  }

  void yardTrees(const Rect& inner, const std::vector<Rect>& footprints) {
    const Rect area = inner.shrunk(1.5);
    if (area.width() < 2 || area.depth() < 2) return;
    const int count =
        static_cast<int>(spec_.yard_tree_density * area.width() * area.depth() / 1000.0 * rng_.uniform(0.5, 1.5) + 0.5);
    for (int i = 0; i < count; ++i)
      for (int attempt = 0; attempt < 10; ++attempt) {
        const Vector2d p(rng_.uniform(area.x0, area.x1), rng_.uniform(area.y0, area.y1));
        const bool blocked = std::any_of(footprints.begin(), footprints.end(),
                                         [&](const Rect& f) { return f.contains(p, spec_.crown_radius.max + 0.5); });
        if (blocked) continue;
        tree(p);
        break;
      }
  }

  // Cars parked along the curb, in the road's parking lane, facing the traffic of that side.
  void parkedCars(const Block& block) {
    for (int side = 0; side < 4; ++side) {
      const RoadLine* road = block.road[side];
      if (!road || road->parking_width <= 0) continue;
      const Side s = blockSide(block.rect, side);
      constexpr double kClearance = 11.0;  // no parking near intersections
      constexpr double kSlot = 6.5;
      for (double along = kClearance; along + kSlot <= s.length - kClearance; along += kSlot) {
        if (!rng_.chance(spec_.parked_car_rate)) continue;
        const CarShape& shape = randomCarShape(rng_);
        const Vector2d p = s.a + s.dir * (along + 0.5 * kSlot + rng_.uniform(-0.5, 0.5)) +
                           s.outward * (0.5 * road->parking_width + rng_.uniform(-0.1, 0.1));
        // Clockwise along the block is the direction of the traffic next to this curb.
        const double heading = std::atan2(-s.dir.y(), -s.dir.x()) + rng_.uniform(-0.03, 0.03);
        const TriangleMesh model = carModel(shape, randomCarPaint(rng_, Surface::ParkedCar), Surface::ParkedCar,
                                            town_.surface_models_.licence_plates);
        appendTransformed(town_.mesh_, model, groundedPose(town_, p, heading, shape.wheelbase(), shape.track()));
      }
    }
  }

  // Lane lines, stop lines and crosswalks on every road between intersections.
  void markings() {
    const RoadGrid& grid = town_.roads_;
    for (const RoadLine& l : grid.columns)
      roadMarkings(l, true, grid.rows, town_.bounds_.min().y(), town_.bounds_.max().y());
    for (const RoadLine& l : grid.rows)
      roadMarkings(l, false, grid.columns, town_.bounds_.min().x(), town_.bounds_.max().x());
  }

  void roadMarkings(const RoadLine& road, bool north_south, const std::vector<RoadLine>& crossing, double lo,
                    double hi) {
    MeshBuilder b(town_.mesh_);
    const auto h = heightFn();
    constexpr double kLift = 0.02;  // above the asphalt, no coplanar faces
    const Material white{Surface::LaneMarking, 0.75f, {235, 235, 230}};
    const Material yellow{Surface::LaneMarking, 0.60f, {228, 188, 42}};
    // World point at distance `along` the road and `lateral` to the left of its centre line (heading +axis).
    auto at = [&](double along, double lateral) {
      return north_south ? Vector2d(road.coordinate - lateral, along) : Vector2d(along, road.coordinate + lateral);
    };
    std::vector<std::pair<double, double>> spans;  // free road between crossings: {start, end}
    std::vector<std::pair<bool, bool>> at_crossing;
    double start = lo;
    bool start_crossing = false;
    for (const RoadLine& c : crossing) {
      spans.push_back({start, c.coordinate - c.halfWidth()});
      at_crossing.push_back({start_crossing, true});
      start = c.coordinate + c.halfWidth();
      start_crossing = true;
    }
    spans.push_back({start, hi});
    at_crossing.push_back({start_crossing, false});

    const double drive = 0.5 * road.median_width + road.lanes_per_direction * road.lane_width;
    const double crosswalk_depth = spec_.crosswalks ? kCrosswalkDepth : 0.0;
    for (std::size_t k = 0; k < spans.size(); ++k) {
      const double keep = 1.0 + crosswalk_depth;
      const double s0 = spans[k].first + (at_crossing[k].first ? keep + 1.0 : 0.0);
      const double s1 = spans[k].second - (at_crossing[k].second ? keep + 1.0 : 0.0);
      if (s1 - s0 < 4) continue;
      // Centre: one yellow line each side of the median (a double line if there is none).
      const double centre = std::max(0.12, 0.5 * road.median_width);
      for (double lateral : {-centre, centre})
        b.groundStrip(at(s0, lateral), at(s1, lateral), 0.12, 4, h, kLift, yellow);
      for (int side : {-1, 1}) {
        for (int lane = 1; lane < road.lanes_per_direction; ++lane) {
          const double lateral = side * (0.5 * road.median_width + lane * road.lane_width);
          for (double d = s0; d + 3 <= s1; d += 9)
            b.groundStrip(at(d, lateral), at(d + 3, lateral), 0.12, 4, h, kLift, white);
        }
        if (road.parking_width > 0) b.groundStrip(at(s0, side * drive), at(s1, side * drive), 0.12, 4, h, kLift, white);
      }
      // Stop lines across the lanes that approach each crossing (traffic keeps right).
      if (at_crossing[k].second) {
        const double d = spans[k].second - keep - 0.2;
        b.groundStrip(at(d, -0.5 * road.median_width), at(d, -drive), 0.4, 4, h, kLift, white);
      }
      if (at_crossing[k].first) {
        const double d = spans[k].first + keep + 0.2;
        b.groundStrip(at(d, 0.5 * road.median_width), at(d, drive), 0.4, 4, h, kLift, white);
      }
      if (spec_.crosswalks) {
        const double half = road.halfWidth() - 0.5;
        for (double lateral = -half; lateral <= half; lateral += 1.0) {
          if (at_crossing[k].second)
            b.groundStrip(at(spans[k].second - keep, lateral), at(spans[k].second - 1.0, lateral), 0.5, 4, h, kLift,
                          white);
          if (at_crossing[k].first)
            b.groundStrip(at(spans[k].first + 1.0, lateral), at(spans[k].first + keep, lateral), 0.5, 4, h, kLift,
                          white);
        }
      }
    }
  }

  Town& town_;
  const TownSpec& spec_;
  Rng rng_, clutter_rng_;
  std::vector<Block> blocks_;
  std::vector<std::pair<double, double>> x_spans_, y_spans_;
};

double Town::roadCrown(double x, double y) const {
  const double slope = surface_models_.road_crown;
  if (slope <= 0) return 0;
  // A parabola across each road, highest on its centre line, level with the terrain
  // at the curbs (slope `slope` there); at crossings the higher of the two.
  double crown = 0;
  auto across = [&](const RoadLine& road, double lateral) {
    const double half = road.halfWidth();
    if (std::abs(lateral) < half) crown = std::max(crown, 0.5 * slope * half * (1 - lateral * lateral / (half * half)));
  };
  for (const RoadLine& road : roads_.columns) across(road, x - road.coordinate);
  for (const RoadLine& road : roads_.rows) across(road, y - road.coordinate);
  return crown;
}

SurfaceDetail Town::surfaceDetail(Surface surface, const Eigen::Vector3d& p, const Eigen::Vector3d& normal,
                                  float reflectivity) const {
  const SurfaceModels& m = surface_models_;
  SurfaceDetail detail{0, reflectivity};
  const std::uint64_t seed = hashKey(layout_seed_, 0x726c6966);
  switch (surface) {
    case Surface::Road:
    case Surface::LaneMarking:
      if (m.road_roughness > 0)
        detail.offset = m.road_roughness *
                        (0.8 * valueNoise(seed, p.x(), p.y(), 1.5) + 0.6 * valueNoise(seed + 1, p.x(), p.y(), 0.4));
      if (surface == Surface::LaneMarking && m.lane_paint_reflectivity > 0)
        detail.reflectivity = static_cast<float>(m.lane_paint_reflectivity);
      break;
    case Surface::Sidewalk:
    case Surface::Plaza:
      if (m.paving_roughness > 0)
        detail.offset = m.paving_roughness * latticeValue(seed, std::floor(p.x() / 0.6), std::floor(p.y() / 0.6), 3);
      break;
    case Surface::BuildingWall: {
      if (std::abs(normal.z()) > 0.3 || (m.window_recess <= 0 && m.ledge_depth <= 0 && m.door_recess <= 0)) break;
      // Each facade on a grid of 2.6 m bays and 3.2 m storeys: a string course along
      // each storey line above the ground storey (0.3 m high), a door in some bays of
      // the ground storey (1 x 2.2 m), and a window in most bays (1.3 x 1.6 m, the sill
      // 0.9 m above its floor).
      const Eigen::Vector2d tangent = Eigen::Vector2d(-normal.y(), normal.x()).normalized();
      const double u = tangent.dot(p.head<2>()), v = p.z() - groundHeight(p.x(), p.y()) - curb_height_;
      const double bay = std::floor(u / kBay), storey = std::floor(v / kStorey);
      const double du = u - kBay * bay, dv = v - kStorey * storey;
      if (m.ledge_depth > 0 && storey >= 1 && dv < 0.3) {
        detail.offset = m.ledge_depth;
        break;
      }
      const auto key = hashKey(seed, static_cast<std::uint64_t>(static_cast<std::int64_t>(bay)),
                               static_cast<std::uint64_t>(static_cast<std::int64_t>(storey)), 5);
      const double bay_draw = unitFromBits(key);
      if (m.door_recess > 0 && storey == 0 && bay_draw < 0.15) {
        if (du > 0.8 && du < 1.8 && dv < 2.2) {
          detail.offset = -m.door_recess;
          detail.reflectivity = 0.7f * reflectivity;
        }
        break;
      }
      const bool in_window = m.window_recess > 0 && storey >= 0 && du > 0.65 && du < 1.95 && dv > 0.9 && dv < 2.5;
      if (in_window && bay_draw > 0.15) {
        detail.offset = -m.window_recess;
        detail.reflectivity = static_cast<float>(m.window_reflectivity);
      }
      break;
    }
    default:
      break;
  }
  return detail;
}

double Town::groundHeight(double x, double y) const {
  double z = roadCrown(x, y);
  for (const Hill& h : hills_) {
    const double dx = x - h.centre.x(), dy = y - h.centre.y();
    z += h.height * std::exp(-(dx * dx + dy * dy) / (2 * h.sigma * h.sigma));
  }
  return z;
}

Town Town::generate(const fs::path& source_file, const std::string& json_text, std::optional<std::uint64_t> layout_seed,
                    bool ideal) {
  Json root;
  try {
    root = Json::parse(json_text);
  } catch (const Json::parse_error& e) {
    const std::size_t byte = std::min<std::size_t>(e.byte, json_text.size());
    const std::size_t line = 1 + std::count(json_text.begin(), json_text.begin() + byte, '\n');
    throw InputError(source_file, line, std::string("not valid JSON: ") + e.what());
  }
  TownSpec spec = parseTownSpec(source_file, root);
  if (layout_seed) spec.layout_seed = *layout_seed;
  Town town;
  town.name_ = spec.name;
  town.description_ = spec.description;
  town.source_file_ = source_file;
  town.layout_seed_ = spec.layout_seed;
  town.source_hash_ = fnv1a(json_text);
  town.driving_ = spec.driving;
  town.curb_height_ = spec.curb_height;
  town.ideal_ = ideal;
  if (!ideal) town.surface_models_ = spec.surfaces;
  TownGenerator(town, spec).generate();
  return town;
}

std::vector<std::string> availableTowns() {
  std::vector<std::string> names;
  const fs::path dir = assetsDir() / "towns";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.path().extension() == ".json") names.push_back(entry.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

fs::path townSceneFile(const std::string& name_or_path) {
  const fs::path file(name_or_path);
  if (file.extension() == ".json" || name_or_path.find('/') != std::string::npos) return file;
  return assetsDir() / "towns" / (name_or_path + ".json");
}

Town loadTown(const std::string& name_or_path, std::optional<std::uint64_t> layout_seed, bool ideal) {
  const fs::path file = townSceneFile(name_or_path);
  if (!fs::exists(file)) {
    if (file.string() != name_or_path) {
      std::string known;
      for (const auto& n : availableTowns()) known += std::string(known.empty() ? "" : ", ") + n;
      throw Error("unknown town '" + name_or_path + "' (known: " + (known.empty() ? "none found" : known) +
                  "; or give a path to a .json scene file)");
    }
    throw InputError(file, "town scene file not found");
  }
  return Town::generate(file, readTextFile(file, kConfigTextBytes, "town scene file"), layout_seed, ideal);
}

}  // namespace lidarloc::sim
