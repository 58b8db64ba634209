#include "pipeline/simulation/town_spec.h"

#include <algorithm>
#include <initializer_list>
#include <set>
#include <string>

#include "pipeline/common/error.h"

namespace lidarloc::sim {
namespace fs = std::filesystem;
using Json = nlohmann::json;
using Eigen::Vector2d;
namespace {

// Reads one JSON object of a scene file, remembering which keys were read so that
// unknown (misspelt) keys are reported. Every error names the file and the key path.
class SpecReader {
 public:
  SpecReader(const fs::path& file, const Json* object, std::string path)
      : file_(file), object_(object), path_(std::move(path)) {
    if (object_ && !object_->is_object()) fail("", "expected an object");
  }

  SpecReader child(const char* key) const {
    used_.insert(key);
    const Json* value = find(key);
    return SpecReader(file_, value, qualified(key));
  }

  double number(const char* key, double fallback, double min, double max) const {
    const Json* v = take(key);
    if (!v) return fallback;
    if (!v->is_number()) fail(key, "expected a number");
    return checked(key, v->get<double>(), min, max);
  }

  int integer(const char* key, int fallback, int min, int max) const {
    const Json* v = take(key);
    if (!v) return fallback;
    if (!v->is_number_integer()) fail(key, "expected an integer");
    return static_cast<int>(checked(key, static_cast<double>(v->get<long long>()), min, max));
  }

  Range range(const char* key, Range fallback, double min, double max) const {
    const Json* v = take(key);
    if (!v) return fallback;
    if (!v->is_array() || v->size() != 2 || !(*v)[0].is_number() || !(*v)[1].is_number())
      fail(key, "expected [min, max], two numbers");
    const Range r{(*v)[0].get<double>(), (*v)[1].get<double>()};
    checked(key, r.min, min, max);
    checked(key, r.max, min, max);
    if (r.min > r.max) fail(key, "min is larger than max");
    return r;
  }

  Vector2d point(const char* key, const Vector2d& fallback, double min, double max) const {
    const Json* v = take(key);
    if (!v) return fallback;
    if (!v->is_array() || v->size() != 2 || !(*v)[0].is_number() || !(*v)[1].is_number())
      fail(key, "expected [x, y], two numbers");
    return {checked(key, (*v)[0].get<double>(), min, max), checked(key, (*v)[1].get<double>(), min, max)};
  }

  std::string text(const char* key, const std::string& fallback,
                   std::initializer_list<const char*> allowed = {}) const {
    const Json* v = take(key);
    if (!v) return fallback;
    if (!v->is_string()) fail(key, "expected a string");
    const std::string s = v->get<std::string>();
    if (allowed.size() == 0) return s;
    std::string list;
    for (const char* a : allowed) {
      if (s == a) return s;
      list += std::string(list.empty() ? "" : ", ") + a;
    }
    fail(key, "'" + s + "' is not one of: " + list);
  }

  bool flag(const char* key, bool fallback) const {
    const Json* v = take(key);
    if (!v) return fallback;
    if (!v->is_boolean()) fail(key, "expected true or false");
    return v->get<bool>();
  }

  // The elements of an array of objects.
  std::vector<SpecReader> objects(const char* key) const {
    const Json* v = take(key);
    std::vector<SpecReader> out;
    if (!v) return out;
    if (!v->is_array()) fail(key, "expected an array of objects");
    for (std::size_t i = 0; i < v->size(); ++i)
      out.emplace_back(file_, &(*v)[i], qualified(key) + "[" + std::to_string(i) + "]");
    return out;
  }

  // Rejects keys that were never read; keys starting with '_' are comments.
  void rejectUnknownKeys() const {
    if (!object_) return;
    for (const auto& [key, value] : object_->items())
      if (!key.empty() && key[0] != '_' && !used_.count(key)) {
        std::string known;
        for (const auto& k : used_) known += std::string(known.empty() ? "" : ", ") + k;
        fail(key, "unknown key (known here: " + known + "; keys starting with '_' are comments)");
      }
  }

  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    const std::string where = key.empty() ? (path_.empty() ? std::string("top level") : path_) : qualified(key);
    throw InputError(file_, where + ": " + message);
  }

 private:
  const Json* find(const char* key) const {
    if (!object_) return nullptr;
    const auto it = object_->find(key);
    return it == object_->end() ? nullptr : &*it;
  }
  const Json* take(const char* key) const {
    used_.insert(key);
    return find(key);
  }
  std::string qualified(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  double checked(const char* key, double v, double min, double max) const {
    if (!std::isfinite(v) || v < min || v > max) {
      std::ostringstream msg;
      msg << v << " is outside [" << min << ", " << max << "]";
      fail(key, msg.str());
    }
    return v;
  }

  fs::path file_;
  const Json* object_;
  std::string path_;
  mutable std::set<std::string> used_;
};

}  // namespace

TownSpec parseTownSpec(const fs::path& file, const Json& root) {
  TownSpec s;
  const SpecReader top(file, &root, "");
  s.name = top.text("name", file.stem().string());
  s.description = top.text("description", "");
  s.layout_seed = static_cast<std::uint64_t>(top.number("layout_seed", 1, 0, 9.007e15));

  const SpecReader grid = top.child("grid");
  s.columns = grid.integer("columns", s.columns, 1, 40);
  s.rows = grid.integer("rows", s.rows, 1, 40);
  s.block_size_x = grid.range("block_size_x", s.block_size_x, 20, 400);
  s.block_size_y = grid.range("block_size_y", s.block_size_y, 20, 400);
  s.margin = grid.number("margin", s.margin, 10, 400);
  s.ground_cell = grid.number("ground_cell", s.ground_cell, 0.5, 10);
  grid.rejectUnknownKeys();

  const SpecReader roads = top.child("roads");
  s.lanes_per_direction = roads.integer("lanes_per_direction", s.lanes_per_direction, 1, 4);
  s.lane_width = roads.number("lane_width", s.lane_width, 2.5, 5);
  s.median_width = roads.number("median_width", s.median_width, 0, 10);
  s.parking_width = roads.number("parking_width", s.parking_width, 0, 4);
  s.arterial_every = roads.integer("arterial_every", s.arterial_every, 0, 40);
  s.arterial_lanes_per_direction = roads.integer("arterial_lanes_per_direction", s.arterial_lanes_per_direction, 1, 4);
  s.arterial_median_width = roads.number("arterial_median_width", s.arterial_median_width, 0, 10);
  s.lane_markings = roads.flag("lane_markings", s.lane_markings);
  s.crosswalks = roads.flag("crosswalks", s.crosswalks);
  roads.rejectUnknownKeys();

  const SpecReader blocks = top.child("blocks");
  s.sidewalk_width = blocks.number("sidewalk_width", s.sidewalk_width, 1, 10);
  s.curb_height = blocks.number("curb_height", s.curb_height, 0.05, 0.4);
  s.block_ground = blocks.text("ground", s.block_ground, {"grass", "plaza"});
  blocks.rejectUnknownKeys();

  const SpecReader b = top.child("buildings");
  s.lot_size = b.range("lot_size", s.lot_size, 6, 200);
  s.setback = b.range("setback", s.setback, 0, 30);
  s.footprint_fill = b.range("footprint_fill", s.footprint_fill, 0.2, 1);
  s.building_height = b.range("height", s.building_height, 2.5, 400);
  s.height_falloff = b.number("height_falloff", s.height_falloff, 0, 1);
  s.empty_lot_rate = b.number("empty_lot_rate", s.empty_lot_rate, 0, 1);
  s.podium_rate = b.number("podium_rate", s.podium_rate, 0, 1);
  s.l_shape_rate = b.number("l_shape_rate", s.l_shape_rate, 0, 1);
  s.gable_roof_rate = b.number("gable_roof_rate", s.gable_roof_rate, 0, 1);
  b.rejectUnknownKeys();

  const SpecReader v = top.child("vegetation");
  s.hedge_rate = v.number("hedge_rate", s.hedge_rate, 0, 1);
  s.hedge_height = v.range("hedge_height", s.hedge_height, 0.3, 4);
  s.street_tree_spacing = v.number("street_tree_spacing", s.street_tree_spacing, 4, 200);
  s.street_tree_rate = v.number("street_tree_rate", s.street_tree_rate, 0, 1);
  s.yard_tree_density = v.number("yard_trees_per_1000m2", s.yard_tree_density, 0, 20);
  s.tree_height = v.range("tree_height", s.tree_height, 2, 40);
  s.crown_radius = v.range("crown_radius", s.crown_radius, 0.5, 10);

  const SpecReader f = top.child("street_furniture");
  s.pole_spacing = f.number("pole_spacing", s.pole_spacing, 5, 500);
  s.pole_height = f.range("pole_height", s.pole_height, 2, 20);
  s.corner_signals = f.flag("corner_signals", s.corner_signals);
  s.parked_car_rate = f.number("parked_car_rate", s.parked_car_rate, 0, 1);

  SurfaceModels& m = s.surfaces;
  const SpecReader sf = top.child("surfaces");
  m.road_crown = sf.number("road_crown", m.road_crown, 0, 0.1);
  m.road_roughness = sf.number("road_roughness", m.road_roughness, 0, 0.1);
  m.paving_roughness = sf.number("paving_roughness", m.paving_roughness, 0, 0.1);
  m.grass_height = sf.number("grass_height", m.grass_height, 0, 1);
  m.grass_extinction = sf.number("grass_extinction", m.grass_extinction, 0, 1000);
  m.window_recess = sf.number("window_recess", m.window_recess, 0, 1);
  m.window_reflectivity = sf.number("window_reflectivity", m.window_reflectivity, 0, 1);
  m.ledge_depth = sf.number("ledge_depth", m.ledge_depth, 0, 1);
  m.door_recess = sf.number("door_recess", m.door_recess, 0, 2);
  m.balcony_rate = sf.number("balcony_rate", m.balcony_rate, 0, 1);
  m.lane_paint_reflectivity = sf.number("lane_paint_reflectivity", m.lane_paint_reflectivity, 0, 4);
  m.licence_plates = sf.flag("licence_plates", m.licence_plates);
  sf.rejectUnknownKeys();
  m.crown_extinction = v.number("crown_extinction", m.crown_extinction, 0, 100);
  m.hedge_extinction = v.number("hedge_extinction", m.hedge_extinction, 0, 100);
  m.clutter_spacing = f.number("clutter_spacing", m.clutter_spacing, 0, 500);
  m.fence_rate = f.number("fence_rate", m.fence_rate, 0, 1);
  v.rejectUnknownKeys();
  f.rejectUnknownKeys();

  for (const SpecReader& h : top.objects("hills")) {
    TownSpec::HillSpec hill;
    hill.centre_fraction = h.point("centre", {0.5, 0.5}, -1, 2);
    hill.sigma = h.number("sigma", 100, 10, 2000);
    hill.height = h.number("height", 10, -100, 100);
    h.rejectUnknownKeys();
    s.hills.push_back(hill);
  }

  const SpecReader d = top.child("driving");
  s.driving.ego_speed_limit_kmh = d.number("ego_speed_limit_kmh", s.driving.ego_speed_limit_kmh, 5, 130);
  const Range traffic_speed =
      d.range("traffic_speed_kmh", {s.driving.traffic_speed_min_kmh, s.driving.traffic_speed_max_kmh}, 5, 130);
  s.driving.traffic_speed_min_kmh = traffic_speed.min;
  s.driving.traffic_speed_max_kmh = traffic_speed.max;
  s.driving.traffic_cars = d.integer("traffic_cars", s.driving.traffic_cars, 0, 500);
  s.driving.turn_rate = d.number("turn_rate", s.driving.turn_rate, 0, 1);
  s.driving.stop_rate = d.number("stop_rate", s.driving.stop_rate, 0, 1);
  const Range stop_seconds = d.range("stop_seconds", {s.driving.stop_seconds_min, s.driving.stop_seconds_max}, 0, 120);
  s.driving.stop_seconds_min = stop_seconds.min;
  s.driving.stop_seconds_max = stop_seconds.max;
  d.rejectUnknownKeys();

  top.rejectUnknownKeys();
  return s;
}

}  // namespace lidarloc::sim
