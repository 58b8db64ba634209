#include "pipeline/localization/map_match.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace lidarloc {
namespace {
// Where the map is not planar its points are up to a resolution apart: a scan point
// on it may lie this many inlier distances from the nearest one.
constexpr float kOffPlaneInlierFactor = 2.5f;
}  // namespace

MapMatch MapMatcher::align(const std::vector<Eigen::Vector3f>& source, const Pose& start,
                           const std::vector<Stage>& stages, double fine_kernel) const {
  MapMatch m;
  m.aligned.motion = start;
  int iterations = 0;
  for (std::size_t s = 0; s < stages.size(); ++s) {
    odometry::AlignmentSettings settings;
    settings.max_correspondence_distance = static_cast<float>(stages[s].second);
    const bool last = s + 1 == stages.size();
    settings.kernel_scale = last ? fine_kernel : kKernelPerDistance * stages[s].second;
    settings.max_iterations = params_.max_iterations;
    settings.convergence_step = params_.convergence;
    m.aligned = odometry::alignToMap(source, *stages[s].first, Pose::Identity(), m.aligned.motion, settings);
    iterations += m.aligned.iterations;
    if (!m.aligned.converged) break;
  }
  m.aligned.iterations = iterations;
  return m;
}

void MapMatcher::assess(const std::vector<Eigen::Vector3f>& source, MapMatch& m, const odometry::LocalMap& map,
                        double inlier_distance, double search_distance) const {
  if (source.empty()) return;
  const Eigen::Matrix3f rotation = m.aligned.motion.linear().cast<float>();
  const Eigen::Vector3f translation = m.aligned.motion.translation().cast<float>();
  const auto plane_limit = static_cast<float>(inlier_distance);
  const float point_limit = kOffPlaneInlierFactor * plane_limit;
  std::size_t on_map = 0;
  Eigen::Matrix2d directions = Eigen::Matrix2d::Zero();
  odometry::LocalMap::Neighbor neighbor;
  for (const Eigen::Vector3f& p : source) {
    const Eigen::Vector3f q = rotation * p + translation;
    if (!map.nearest(q, static_cast<float>(search_distance), neighbor)) continue;
    const Eigen::Vector4f plane = map.plane(neighbor.voxel);
    if (plane.head<3>().squaredNorm() > 0) {
      if (!(std::abs(plane.head<3>().dot(q) + plane.w()) < plane_limit)) continue;
      const Eigen::Vector2d n = plane.head<2>().cast<double>();
      directions.noalias() += n * n.transpose();
    } else {
      if (!(neighbor.distance2 < point_limit * point_limit)) continue;
      directions += 0.5 * Eigen::Matrix2d::Identity();
    }
    ++on_map;
  }
  m.inlier_ratio = static_cast<double>(on_map) / static_cast<double>(source.size());
  if (on_map == 0) return;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(directions / static_cast<double>(on_map));
  m.constraint = eigen.eigenvalues()(0);
}

}  // namespace lidarloc
