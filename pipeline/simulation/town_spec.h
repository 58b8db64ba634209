#pragma once
// What a town scene file (assets/towns/*.json) asks for, read and checked: every key
// with its range, unknown keys refused, errors naming the file and the key path.
// Internal to the simulation: town.cpp generates the town from it.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/simulation/random.h"
#include "pipeline/simulation/town.h"

namespace lidarloc::sim {

struct Range {
  double min = 0, max = 0;
  double draw(Rng& rng) const { return rng.uniform(min, max); }
};

struct TownSpec {
  std::string name, description;
  std::uint64_t layout_seed = 1;
  // grid
  int columns = 4, rows = 4;
  Range block_size_x{60, 90}, block_size_y{60, 90};
  double margin = 40;
  double ground_cell = 2.0;
  // roads
  int lanes_per_direction = 1;
  double lane_width = 3.5, median_width = 0, parking_width = 2.3;
  int arterial_every = 0, arterial_lanes_per_direction = 2;
  double arterial_median_width = 0.6;
  bool lane_markings = true, crosswalks = false;
  // blocks
  double sidewalk_width = 3.0, curb_height = 0.15;
  std::string block_ground = "grass";
  // buildings
  Range lot_size{15, 30}, setback{0, 1}, footprint_fill{1, 1}, building_height{8, 30};
  double height_falloff = 0, empty_lot_rate = 0.05, podium_rate = 0, l_shape_rate = 0, gable_roof_rate = 0;
  // vegetation and street furniture
  double hedge_rate = 0;
  Range hedge_height{0.8, 1.5};
  double street_tree_spacing = 15, street_tree_rate = 0.5, yard_tree_density = 0;
  Range tree_height{5, 9}, crown_radius{1.5, 3};
  double pole_spacing = 30;
  Range pole_height{6, 8};
  bool corner_signals = false;
  double parked_car_rate = 0.4;
  // hills, as fractions of the road grid's extent
  struct HillSpec {
    Eigen::Vector2d centre_fraction;
    double sigma, height;
  };
  std::vector<HillSpec> hills;
  SurfaceModels surfaces{0.02, 0.012, 0.006, 0.1, 25, 0.5, 2.0, 0.12, 0.06, 0.08, 0.25, 0.3, 1.2, 15, 0.5, true};
  DrivingRules driving;
};

TownSpec parseTownSpec(const std::filesystem::path& file, const nlohmann::json& root);

}  // namespace lidarloc::sim
