#include "pipeline/localization/localization_params.h"

#include <charconv>
#include <cmath>
#include <vector>

#include "pipeline/common/error.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/registration/parameters.h"

namespace lidarloc {
using nlohmann::json;
namespace {

double parseNumber(const std::string& text) {
  double value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value))
    throw Error("'" + text + "' is not a number (expected gt, global or X,Y,Z,YAW_DEG)");
  return value;
}

}  // namespace

LocalizationParams LocalizationParams::fromParameters(const json& params) {
  const ParameterReader p("localize", params);
  LocalizationParams l;
  l.min_range = p.positive("min_range", true);
  l.max_range = p.positive("max_range");
  if (l.min_range >= l.max_range) throw Error("localize parameter 'min_range' must be below max_range");
  l.map_voxel = p.positive("map_voxel");
  l.map_points_per_voxel = p.integer("map_points_per_voxel", 1);
  if (l.map_points_per_voxel > 255) throw Error("localize parameter 'map_points_per_voxel' must be at most 255");
  l.source_voxel = p.positive("source_voxel");
  l.tracking_distance = p.positive("tracking_distance");
  l.fine_distance = p.positive("fine_distance");
  l.max_iterations = p.integer("max_iterations", 1);
  l.convergence = p.positive("convergence");
  l.inlier_distance = p.positive("inlier_distance");
  l.min_inlier_ratio = p.ratio("min_inlier_ratio");
  l.min_constraint = p.positive("min_constraint", true);
  l.max_correction_m = p.positive("max_correction_m");
  l.max_correction_deg = p.positive("max_correction_deg");
  l.lost_after = p.integer("lost_after", 1);
  l.acquire_voxel = p.positive("acquire_voxel");
  l.acquire_distance = p.positive("acquire_distance");
  l.acquire_yaw_deg = p.positive("acquire_yaw_deg", true);
  if (l.acquire_yaw_deg > 180) throw Error("localize parameter 'acquire_yaw_deg' must be at most 180");
  return l;
}

json LocalizationParams::toJson() const {
  return {{"min_range", min_range},
          {"max_range", max_range},
          {"map_voxel", map_voxel},
          {"map_points_per_voxel", map_points_per_voxel},
          {"source_voxel", source_voxel},
          {"tracking_distance", tracking_distance},
          {"fine_distance", fine_distance},
          {"max_iterations", max_iterations},
          {"convergence", convergence},
          {"inlier_distance", inlier_distance},
          {"min_inlier_ratio", min_inlier_ratio},
          {"min_constraint", min_constraint},
          {"max_correction_m", max_correction_m},
          {"max_correction_deg", max_correction_deg},
          {"lost_after", lost_after},
          {"acquire_voxel", acquire_voxel},
          {"acquire_distance", acquire_distance},
          {"acquire_yaw_deg", acquire_yaw_deg}};
}

const char* startKindName(LocalizationStart::Kind kind) {
  switch (kind) {
    case LocalizationStart::Kind::GroundTruth:
      return "gt";
    case LocalizationStart::Kind::Guess:
      return "guess";
    case LocalizationStart::Kind::Global:
      return "global";
  }
  return "";
}

LocalizationStart parseLocalizationStart(const std::string& text) {
  LocalizationStart start;
  if (text == "gt") return start;
  if (text == "global") {
    start.kind = LocalizationStart::Kind::Global;
    return start;
  }
  std::vector<double> values;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    values.push_back(parseNumber(text.substr(begin, comma - begin)));
    begin = comma + 1;
  }
  if (values.size() != 4)
    throw Error("expected gt, global or four numbers X,Y,Z,YAW_DEG, got " + std::to_string(values.size()));
  for (int i = 0; i < 3; ++i)
    if (std::abs(values[i]) > 1e9) throw Error("a position beyond 1e9 m");
  start.kind = LocalizationStart::Kind::Guess;
  start.guess = makePose({values[0], values[1], values[2]}, RollPitchYaw{0, 0, values[3] * kRadiansPerDegree});
  return start;
}

}  // namespace lidarloc
