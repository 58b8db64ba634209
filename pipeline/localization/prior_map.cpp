#include "pipeline/localization/prior_map.h"

#include <cmath>

#include "lidarloc/version.h"
#include "pipeline/common/error.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/utc_time.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kInfoFile = "map.json";
constexpr const char* kPointsFile = "map.pcd";

json boundsJson(const Eigen::AlignedBox3f& box) {
  if (box.isEmpty()) return nullptr;
  return {{"min", {box.min().x(), box.min().y(), box.min().z()}},
          {"max", {box.max().x(), box.max().y(), box.max().z()}}};
}

const json& requireKey(const json& info, const char* key, const fs::path& file) {
  if (!info.contains(key)) throw InputError(file, std::string("has no \"") + key + "\"");
  return info[key];
}

}  // namespace

Eigen::AlignedBox3f PriorMap::bounds() const {
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& p : cloud.points) box.extend(p);
  return box;
}

void writePriorMap(const PriorMap& map, const fs::path& dir, const OutputPolicy& policy) {
  if (map.cloud.empty()) throw Error("the map has no points: nothing to write to " + dir.string());
  AtomicDirectory out(dir, policy);
  writePcd(out.path() / kPointsFile, map.cloud);
  const json info = {{"format", "lidarloc prior map"},
                     {"format_version", kPriorMapFormatVersion},
                     {"lidarloc_version", kVersion},
                     {"created_utc", utcTime("%Y-%m-%dT%H:%M:%SZ")},
                     {"frame", map.frame},
                     {"resolution_m", map.resolution},
                     {"points", map.cloud.size()},
                     {"points_file", kPointsFile},
                     {"bounds", boundsJson(map.bounds())},
                     {"source", map.source}};
  writeFileAtomically(out.path() / kInfoFile, dumpJson(info));
  throwIfInterrupted();
  out.commit();
}

bool isPriorMapFolder(const fs::path& dir) { return fs::is_directory(dir) && fs::exists(dir / kInfoFile); }

json readPriorMapInfo(const fs::path& dir) {
  const fs::path file = dir / kInfoFile;
  if (!fs::is_directory(dir)) throw InputError(dir, "is not a map folder (made by `lidarloc map`)");
  if (!fs::exists(file)) throw InputError(file, "missing: not a map folder (made by `lidarloc map`)");
  const json info = readJsonFile(file);
  if (!info.is_object()) throw InputError(file, "is not a JSON object");
  const json& version = requireKey(info, "format_version", file);
  if (!version.is_number_integer() || version.get<long long>() != kPriorMapFormatVersion)
    throw InputError(file, "format_version " + jsonForMessage(version) + " is not supported (this lidarloc reads " +
                               std::to_string(kPriorMapFormatVersion) + ")");
  const json& resolution = requireKey(info, "resolution_m", file);
  if (!resolution.is_number() || !(resolution.get<double>() > 0) || !std::isfinite(resolution.get<double>()))
    throw InputError(file, "resolution_m must be a positive number, got " + jsonForMessage(resolution));
  const json& points = requireKey(info, "points", file);
  if (!points.is_number_unsigned() || points.get<std::uint64_t>() == 0)
    throw InputError(file, "points must be a positive integer, got " + jsonForMessage(points));
  if (!requireKey(info, "frame", file).is_string()) throw InputError(file, "frame must be a string");
  return info;
}

PriorMap readPriorMap(const fs::path& dir) {
  const json info = readPriorMapInfo(dir);
  const fs::path points_file = dir / kPointsFile;
  ScanReadStats stats;
  PriorMap map;
  map.folder = dir;
  map.cloud = readScan(points_file, &stats);
  const std::uint64_t expected = info["points"].get<std::uint64_t>();
  if (stats.dropped_nonfinite > 0 || map.cloud.size() != expected)
    throw InputError(points_file, "holds " + std::to_string(map.cloud.size() + stats.dropped_nonfinite) +
                                      " points but " + (dir / kInfoFile).string() + " says " +
                                      std::to_string(expected));
  map.cloud.time.clear();
  map.resolution = info["resolution_m"].get<double>();
  map.frame = info["frame"].get<std::string>();
  map.source = info.value("source", json::object());
  return map;
}

json priorMapRunEntry(const fs::path& dir, const PriorMap& map) {
  return {{"path", fs::absolute(dir).lexically_normal().string()},
          {"points", map.cloud.size()},
          {"resolution_m", map.resolution}};
}

std::optional<fs::path> priorMapOfRun(const json& run_json) {
  const json::json_pointer path("/parameters/map/path");
  if (!run_json.is_object() || !run_json.contains(path) || !run_json[path].is_string()) return std::nullopt;
  return fs::path(run_json[path].get<std::string>());
}

}  // namespace lidarloc
