#pragma once
// lidarloc's figures, defined from plain data: trajectories, per-frame errors, drift
// curves, scans, a town mesh. Each function returns a viz::Figure (title, legend,
// panels) that the headless backend renders to PNG and the viewer can show.
//
// Colours: the reference is always black; each method keeps the colour of its place
// in the MethodColors list in every figure. Angles are shown in degrees.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"
#include "viz/figure.h"

namespace lidarloc::plots {

// A trajectory with a time per pose [s] (any origin: figures share the reference's).
struct PoseSeries {
  std::string name;
  std::vector<double> times;
  std::vector<Pose> poses;
  std::string time_label = "time [s]";  // "frame" when the times are frame numbers
  // Loop closures (a slam run's accepted loops): pairs of indices into poses, drawn
  // between the two poses on the path figure.
  std::vector<std::pair<std::size_t, std::size_t>> loops;
};

// One colour per method name, by its position in the list.
class MethodColors {
 public:
  explicit MethodColors(std::vector<std::string> methods) : methods_(std::move(methods)) {}
  viz::Color color(const std::string& method) const;
  const std::vector<std::string>& methods() const { return methods_; }

 private:
  std::vector<std::string> methods_;
};

// Per-frame errors of one method against the reference, at associated frames.
struct MethodErrors {
  std::string method;
  std::vector<double> times;
  std::string time_label = "time [s]";
  std::vector<Eigen::Vector3d> translation;  // estimate - reference per axis x, y, z [m]
  std::vector<Eigen::Vector3d> rotation;     // roll, pitch, yaw differences, wrapped [rad]
  std::vector<double> ate;                   // translation error after alignment [m]
  std::vector<Eigen::Vector3d> positions;    // aligned estimated positions [m]
  // The aligned translation error in the reference sensor frame: longitudinal (x,
  // forward), lateral (y, left), vertical (z) [m].
  std::vector<Eigen::Vector3d> vehicle_translation;
};

// KITTI-style drift of one method per segment length.
struct DriftCurve {
  std::string method;
  std::vector<double> lengths;                // [m]
  std::vector<double> translation_percent;    // [%]
  std::vector<double> rotation_deg_per_100m;  // [deg/100 m]
};

struct MethodSummary {
  std::string method;
  double ate_rmse = 0;       // [m]
  std::optional<double> hz;  // frames per second; unknown without a run.json
};

// A triangle mesh with a colour per triangle (a town).
struct ColoredMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<viz::Color> triangle_colors;
};

// 1. The path in the x-y plane and in the x-z plane, reference and each estimate; an
// estimate's loop closures as thin lines in its colour in the top view.
viz::Figure pathFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                       const MethodColors& colors, const std::string& subtitle);
// 2. x, y, z over time.
viz::Figure positionFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                           const MethodColors& colors, const std::string& subtitle);
// 3. Roll, pitch, yaw over time (yaw unwrapped so that it does not jump at +-180 deg).
viz::Figure orientationFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                              const MethodColors& colors, const std::string& subtitle);
// 4. The orientation quaternion w, x, y, z over time (sign kept continuous).
viz::Figure quaternionFigure(const PoseSeries& reference, const std::vector<PoseSeries>& estimates,
                             const MethodColors& colors, const std::string& subtitle);
// 5. Per-axis translation and rotation errors over time.
viz::Figure axisErrorFigure(const std::vector<MethodErrors>& errors, const MethodColors& colors,
                            const std::string& subtitle);
// 6. Each method's aligned path coloured by its translation error, over the reference;
// each panel with its own colour scale, zero to that method's largest error.
viz::Figure ateFigure(const PoseSeries& reference, const std::vector<MethodErrors>& errors, const MethodColors& colors,
                      const std::string& subtitle);
// 7. KITTI-style drift against segment length, translation and rotation.
viz::Figure driftFigure(const std::vector<DriftCurve>& curves, const MethodColors& colors, const std::string& subtitle);
// 8. ATE RMSE and processing rate per method.
viz::Figure comparisonFigure(const std::vector<MethodSummary>& summaries, const MethodColors& colors,
                             const std::string& subtitle);

// 12. The error as the vehicle feels it: translation error, longitudinal and lateral
// error (in the reference sensor frame) and yaw error over time.
viz::Figure vehicleErrorFigure(const std::vector<MethodErrors>& errors, const MethodColors& colors,
                               const std::string& subtitle);

// 9. Two consecutive scans before and after alignment, coloured by scan: target (the
// later scan) in its own frame, source moved by the identity (before) and by
// source_to_target (after: the method's estimate of T mapping source points into
// the target frame). Points beyond crop_radius [m] of the target sensor are left out.
viz::Figure alignmentFigure(const PointCloud& target, const PointCloud& source, const Pose& source_to_target,
                            const std::string& method, const std::string& subtitle, double crop_radius = 40);

// Scans placed by poses into one cloud, voxel-downsampled so that a map of hundreds
// of scans stays a few million points; points beyond max_range [m] of their sensor
// are left out.
std::vector<Eigen::Vector3f> accumulateMap(const std::vector<const PointCloud*>& scans, const std::vector<Pose>& poses,
                                           double voxel_size, double max_range);

// 10. The map accumulated from the estimated poses beside the one from the reference
// poses, each with both trajectories drawn in, coloured by height on one scale.
viz::Figure mapFigure(const std::vector<Eigen::Vector3f>& reference_map,
                      const std::vector<Eigen::Vector3f>& estimated_map, const PoseSeries& reference,
                      const PoseSeries& estimate, const MethodColors& colors, const std::string& subtitle);

// 11. A bird's-eye view of a whole town with the route driven.
viz::Figure townFigure(const ColoredMesh& town, const std::vector<Eigen::Vector3d>& route, const std::string& town_name,
                       const std::string& subtitle);

// What figure 13 shows of a prior map around a path [m].
inline constexpr double kPriorMapMargin = 40.0;

// The highest point of each cell_size cell within [lo, hi] in x and y: what a view from
// above shows of a map, at a fraction of its points. At most kTopSurfaceMaxCells cells.
inline constexpr std::size_t kTopSurfaceMaxCells = 16'000'000;
std::vector<Eigen::Vector3f> topSurface(const PointCloud& map, double cell_size, const Eigen::Vector2d& lo,
                                        const Eigen::Vector2d& hi);

// 13. A prior map from above (topSurface's points of cell_size cells), coloured by
// height, with the path a localization tracked in it (map frame, not aligned), the
// reference path and the frames it flagged.
viz::Figure priorMapFigure(const std::vector<Eigen::Vector3f>& map_points, double cell_size,
                           const PoseSeries& reference, const PoseSeries& estimate,
                           const std::vector<Eigen::Vector3d>& flagged, const MethodColors& colors,
                           const std::string& subtitle);

// A map's points with their distances to the true surfaces (`lidarloc map-eval`).
struct MapErrors {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> distance;       // [m], one per point
  std::vector<std::uint8_t> moving;  // on a traffic car's path: shown apart, in magenta
  double scale_max = 0.5;            // [m] the colour scale's top (and the histogram's right end)
  double radius = 0.1;               // [m] the completeness radius, marked on the histogram
  // The worst cells from above (min and max corners), worst first.
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> worst_areas;
};

// 14. The map from above coloured by each point's distance to the true surfaces (per
// cell the point with the largest), the worst areas outlined, and a histogram of
// the distances of its static points.
viz::Figure mapAccuracyFigure(const MapErrors& errors, const std::string& subtitle);
// 15. The worst areas close up, in perspective, every point coloured by its distance.
viz::Figure worstAreasFigure(const MapErrors& errors, const std::string& subtitle);

}  // namespace lidarloc::plots
