#pragma once
// A prior map for localization: voxelized points of the static world in a fixed
// world frame, as `lidarloc map` writes it and `lidarloc localize` reads it.
//
// On disk a map is a folder:
//   map.pcd    binary PCD (x y z intensity, float32): opens in PCL and CloudCompare
//   map.json   format version, frame, resolution, bounds, point count, source
// Points are voxel centroids, at most one per cell of `resolution`.
#include <Eigen/Geometry>
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "pipeline/common/atomic_output.h"
#include "pipeline/recording/point_cloud.h"

namespace lidarloc {

inline constexpr int kPriorMapFormatVersion = 1;

struct PriorMap {
  PointCloud cloud;              // map frame; intensity: reflectivity (survey) or mean intensity (scans)
  double resolution = 0;         // [m] voxel edge
  std::string frame;             // what the map frame is, in words
  nlohmann::json source;         // how it was made: {"kind": "survey"|"recording", ...}
  std::filesystem::path folder;  // where readPriorMap read it from (empty for a map made here)

  Eigen::AlignedBox3f bounds() const;
};

// Writes MAP/ atomically (see atomic_output.h).
void writePriorMap(const PriorMap& map, const std::filesystem::path& dir, const OutputPolicy& policy);
// Reads a folder written by writePriorMap; InputError naming the file on anything
// missing, malformed or inconsistent (point count, resolution, version).
PriorMap readPriorMap(const std::filesystem::path& dir);
// True when dir looks like a map folder (has map.json), for `lidarloc info`.
bool isPriorMapFolder(const std::filesystem::path& dir);
// map.json of a map folder, validated, without reading the points.
nlohmann::json readPriorMapInfo(const std::filesystem::path& dir);

// run.json of a `lidarloc localize` run names its map in parameters.map: this entry
// (absolute path, points, resolution), so that figures and the viewer find it again.
nlohmann::json priorMapRunEntry(const std::filesystem::path& dir, const PriorMap& map);
// The map folder a run.json names that way; nullopt when it names none.
std::optional<std::filesystem::path> priorMapOfRun(const nlohmann::json& run_json);

}  // namespace lidarloc
