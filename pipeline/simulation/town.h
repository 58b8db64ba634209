#pragma once
// A procedural town generated from a JSON scene file (assets/towns/<name>.json; the
// format is described in assets/towns/README.md): a grid of straight roads with
// lanes, blocks raised by a curb with sidewalks, buildings, poles, trees, hedges,
// parked cars, and hills that the roads follow. Generation is deterministic: the same
// file and layout seed give the same triangles on every machine.
//
// World frame: lidarloc's right-handed frame, x east, y north, z up, metres. Traffic
// drives on the right.
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/simulation/mesh.h"

namespace lidarloc::sim {

// One straight road of the grid. Every road crosses the whole town.
struct RoadLine {
  double coordinate = 0;  // x of a north-south road, y of an east-west road
  int lanes_per_direction = 1;
  double lane_width = 3.5;
  double median_width = 0;
  double parking_width = 0;

  // Centre line to curb.
  double halfWidth() const { return 0.5 * median_width + lanes_per_direction * lane_width + parking_width; }
  // Distance of a driving lane's centre to the right of the centre line (lane 0 is the innermost).
  double laneOffset(int lane) const { return 0.5 * median_width + (lane + 0.5) * lane_width; }
};

struct RoadGrid {
  std::vector<RoadLine> columns;  // north-south roads, by increasing x
  std::vector<RoadLine> rows;     // east-west roads, by increasing y
  // From the crossing road's curb back to the stop line (a crosswalk lies between).
  double stop_line_setback = 1.2;
  Eigen::Vector2d intersection(int column, int row) const { return {columns[column].coordinate, rows[row].coordinate}; }
};

struct Hill {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double sigma = 100;  // Gaussian radius, metres
  double height = 10;  // metres
};

// How vehicles drive in this town.
struct DrivingRules {
  double ego_speed_limit_kmh = 50;
  double traffic_speed_min_kmh = 25, traffic_speed_max_kmh = 45;
  int traffic_cars = 20;
  double turn_rate = 0.5;   // chance to turn (left or right) at an intersection
  double stop_rate = 0.25;  // chance to stop at an intersection (stop sign, red light)
  double stop_seconds_min = 1, stop_seconds_max = 3;
};

// The town's surfaces below the scale of its triangles, as the LIDAR sees them (each
// off at 0; an ideal town has them all off). Lengths in metres.
struct SurfaceModels {
  double road_crown = 0;        // cross slope of the roads at the curb (a parabolic crown), m/m
  double road_roughness = 0;    // RMS height of the asphalt's unevenness (wavelengths 0.4-1.5 m)
  double paving_roughness = 0;  // RMS height offset of each 0.6 m slab of sidewalks and plazas
  double grass_height = 0;      // the grass layer on the ground of the blocks
  double grass_extinction = 0;  // 1/m, the leaf density of the grass layer
  double crown_extinction = 0;  // 1/m; 0: tree crowns are solid surfaces
  double hedge_extinction = 0;  // 1/m; 0: hedges are solid surfaces
  double window_recess = 0;     // windows set back into the facades; 0: flat facades
  double window_reflectivity = 0.06;
  double ledge_depth = 0;   // a string course at every storey line above the ground storey stands out this far
  double door_recess = 0;   // doors set back into the ground storey's bays
  double balcony_rate = 0;  // share of the facades of flat-roofed buildings of 3 storeys or more with balconies
  // Glass-beaded lane paint; above 1 a retroreflector; 0: the paint's diffuse reflectivity.
  double lane_paint_reflectivity = 0;
  double clutter_spacing = 0;   // street furniture along the sidewalks every so many metres; 0: none
  double fence_rate = 0;        // share of the garden edges without a hedge that have a fence
  bool licence_plates = false;  // retroreflective plates on the cars
};

// What a LIDAR return sees of a surface point beyond its triangle.
struct SurfaceDetail {
  double offset = 0;  // m along the outward surface normal
  float reflectivity = 0;
};

class Town {
 public:
  const std::string& name() const { return name_; }
  const std::string& description() const { return description_; }
  const std::filesystem::path& sourceFile() const { return source_file_; }
  std::uint64_t layoutSeed() const { return layout_seed_; }
  // FNV-1a of the scene file's bytes: a recording names the exact town it was made in.
  std::uint64_t sourceHash() const { return source_hash_; }

  // The static world (everything but the moving traffic).
  const TriangleMesh& mesh() const { return mesh_; }
  const RoadGrid& roads() const { return roads_; }
  const std::vector<Hill>& hills() const { return hills_; }
  const DrivingRules& driving() const { return driving_; }
  Eigen::AlignedBox2d bounds() const { return bounds_; }
  // Height of the road surface (the smooth ground that the heightfield triangulates).
  double groundHeight(double x, double y) const;
  // The curb height: sidewalks and blocks stand this much above the road.
  double curbHeight() const { return curb_height_; }
  const SurfaceModels& surfaceModels() const { return surface_models_; }
  bool ideal() const { return ideal_; }
  // The relief and reflectivity at a point of a surface (normal: unit, outwards).
  SurfaceDetail surfaceDetail(Surface surface, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                              float reflectivity) const;

  // Generates a town from a parsed scene file (see loadTown).
  // ideal: without the surface models, street clutter and plates (the geometry of
  // exact planes and solid vegetation that tests of exact geometry need).
  static Town generate(const std::filesystem::path& source_file, const std::string& json_text,
                       std::optional<std::uint64_t> layout_seed, bool ideal = false);

 private:
  Town() = default;
  friend class TownGenerator;

  std::string name_, description_;
  std::filesystem::path source_file_;
  std::uint64_t layout_seed_ = 0, source_hash_ = 0;
  TriangleMesh mesh_;
  RoadGrid roads_;
  std::vector<Hill> hills_;
  DrivingRules driving_;
  Eigen::AlignedBox2d bounds_;
  double curb_height_ = 0.15;
  SurfaceModels surface_models_;
  bool ideal_ = false;
  double roadCrown(double x, double y) const;
};

// A town by name (assets/towns/<name>.json) or by path to a .json file. Errors name
// the file and the offending key. layout_seed overrides the file's "layout_seed".
Town loadTown(const std::string& name_or_path, std::optional<std::uint64_t> layout_seed = std::nullopt,
              bool ideal = false);
// The scene file loadTown reads for a name or path (which may not exist).
std::filesystem::path townSceneFile(const std::string& name_or_path);
// Names of the towns in assets/towns/.
std::vector<std::string> availableTowns();

}  // namespace lidarloc::sim
