#pragma once
// How accurate and how complete a map is (`lidarloc map-eval`): measured against the
// true surfaces of the simulated town it was made in, or against a reference map.
//
// Accuracy: each map point's distance to the town's static surfaces (the closest point
// of the town mesh, by Embree's point query; 0 inside a tree crown or a hedge, volumes
// that rays stop in at any depth), or to the reference map's surface near it. Points
// off the static world (farther than the completeness radius) inside a traffic car's
// box at some frame (from the recording's traffic file) are counted apart: they are
// moving objects left in the map, not errors of its geometry.
//
// Completeness: the share of the true surfaces visible from the route that has a map
// point within `completeness_radius`. The surfaces are sampled at random, uniformly by
// area; a sample is visible when a ray from a route viewpoint reaches it unoccluded,
// within the sensor's range and elevation band. Against a reference map: the share of
// the reference's points with a map point that near.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/simulation/simulation.h"
#include "pipeline/simulation/town.h"

namespace lidarloc {

struct MapAccuracyOptions {
  double completeness_radius = 0.10;  // [m]
  // [m] distances are looked for up to here; a point farther from every surface counts
  // as this far (and as "beyond").
  double max_distance = 2.0;
  double moving_margin = 0.25;  // [m] around a traffic car's box
  // Completeness in a town: the route's viewpoints, and what a viewpoint sees.
  double view_range = 80.0;            // [m]
  double lower_elevation_deg = -30.0;  // [deg] below the horizon at the viewpoint
  double upper_elevation_deg = 30.0;   // [deg] above it
  double samples_per_square_metre = 4.0;
  double area_cell = 10.0;  // [m] the cells of the worst areas
  std::size_t worst_areas = 5;
  // In a town: first move the map rigidly onto the town's solid surfaces (point-to-plane
  // ICP against the mesh), for a map in a frame of its own (slam's, odometry's).
  bool align = false;
};

// Mean, median, 95th percentile and maximum of a set of distances [m].
struct DistanceStats {
  std::size_t count = 0;
  double mean = 0, median = 0, p95 = 0, max = 0;
  double within_radius = 0;  // share within the completeness radius
};

// A cell of the map (from above) where the static points' median error is largest.
struct WorstArea {
  Eigen::Vector2d min = Eigen::Vector2d::Zero(), max = Eigen::Vector2d::Zero();  // [m]
  std::size_t points = 0;
  double median = 0, p95 = 0;  // [m]
};

struct MapAccuracy {
  std::string against;  // "town downtown" or "reference map /path"
  // Per map point, in the map's order.
  std::vector<float> distance;       // [m], at most max_distance
  std::vector<std::uint8_t> moving;  // on a traffic car's path
  bool moving_known = false;         // the traffic was known (a simulated recording's traffic file)
  DistanceStats static_points;       // the map's geometry: every point not moving
  DistanceStats moving_points;
  std::size_t beyond = 0;  // static points with no surface within max_distance
  // Completeness: share (0..1) of the visible samples (or reference points) covered.
  double completeness = 0;
  std::size_t visible_samples = 0, covered_samples = 0;
  double visible_area = 0;  // [m^2] in a town; 0 against a reference
  std::size_t viewpoints = 0;
  std::vector<WorstArea> worst_areas;
  std::optional<Pose> alignment;  // with options.align: the map's points moved by this
  MapAccuracyOptions options;
};

// Route viewpoints for completeness: sensor positions at least `spacing` apart along
// a trajectory.
std::vector<Eigen::Vector3f> viewpointsAlong(const std::vector<Eigen::Vector3d>& positions, double spacing);

// The map against the town's static world. traffic: the recording's traffic (each
// car at each frame), or null when it is not known.
MapAccuracy mapAccuracyInTown(const PriorMap& map, const sim::Town& town,
                              const std::vector<Eigen::Vector3f>& viewpoints,
                              const std::vector<sim::RecordedTrafficCar>* traffic, const MapAccuracyOptions& options);

// Accuracy alone (no completeness, no alignment) of points in the town's frame: what
// the report colours a map by.
MapAccuracy pointAccuracyInTown(const std::vector<Eigen::Vector3f>& points, const sim::Town& town,
                                const std::vector<sim::RecordedTrafficCar>* traffic, const MapAccuracyOptions& options);

// The map against a reference map of the same frame.
MapAccuracy mapAccuracyAgainstReference(const PriorMap& map, const PriorMap& reference,
                                        const MapAccuracyOptions& options);

// metrics.json and metrics.md of `map-eval`.
nlohmann::json mapAccuracyJson(const MapAccuracy& accuracy, const PriorMap& map);
std::string mapAccuracyMarkdown(const MapAccuracy& accuracy, const PriorMap& map);

}  // namespace lidarloc
