#include "pipeline/registration/odometry/scan_to_map.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "pipeline/registration/odometry/rigid_motion.h"

namespace lidarloc::odometry {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct NormalEquations {
  Matrix6d JTJ = Matrix6d::Zero();
  Vector6d JTr = Vector6d::Zero();
  double squared_distance_sum = 0;
  std::size_t correspondences = 0;

  NormalEquations& operator+=(const NormalEquations& o) {
    JTJ += o.JTJ;
    JTr += o.JTr;
    squared_distance_sum += o.squared_distance_sum;
    correspondences += o.correspondences;
    return *this;
  }
};

// The residuals are linearised for a perturbation on the right, pose * exp(twist),
// so the Jacobians use sensor-frame coordinates, which stay small and well
// conditioned however far the map frame has travelled.
NormalEquations buildNormalEquations(const std::vector<Eigen::Vector3f>& source, const LocalMap& map, const Pose& pose,
                                     const AlignmentSettings& settings) {
  const Eigen::Matrix3f rotation = pose.linear().cast<float>();
  const Eigen::Vector3f translation = pose.translation().cast<float>();
  const Eigen::Matrix3d rotation_t = pose.linear().transpose();
  const double kernel2 = settings.kernel_scale * settings.kernel_scale;
  auto weightOf = [kernel2](double r2) {
    const double s = kernel2 / (kernel2 + r2);  // Geman-McClure
    return s * s;
  };

  auto accumulate = [&](const tbb::blocked_range<std::size_t>& range, NormalEquations sum) {
    LocalMap::Neighbor neighbor;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Eigen::Vector3f q = rotation * source[i] + translation;
      if (!map.nearest(q, settings.max_correspondence_distance, neighbor)) continue;
      sum.squared_distance_sum += neighbor.distance2;
      ++sum.correspondences;
      const Eigen::Vector3d p = source[i].cast<double>();
      const Eigen::Vector4f plane = map.plane(neighbor.voxel);
      if (settings.point_to_plane && plane.x() * plane.x() + plane.y() * plane.y() + plane.z() * plane.z() > 0) {
        const double r = plane.head<3>().dot(q) + plane.w();
        const Eigen::Vector3d n = rotation_t * plane.head<3>().cast<double>();
        Vector6d J;
        J << n, p.cross(n);
        const double w = weightOf(r * r);
        sum.JTJ.noalias() += (w * J) * J.transpose();
        sum.JTr.noalias() += (w * r) * J;
      } else {
        const Eigen::Vector3d e = rotation_t * (q - neighbor.point).cast<double>();
        Eigen::Matrix<double, 3, 6> J;
        J.leftCols<3>().setIdentity();
        J.rightCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;  // -[p]x
        const double w = weightOf(e.squaredNorm());
        sum.JTJ.noalias() += J.transpose() * (w * J);
        sum.JTr.noalias() += J.transpose() * (w * e);
      }
    }
    return sum;
  };
  return tbb::parallel_deterministic_reduce(tbb::blocked_range<std::size_t>(0, source.size(), 256), NormalEquations{},
                                            accumulate,
                                            [](NormalEquations a, const NormalEquations& b) { return a += b; });
}

}  // namespace

AlignmentResult alignToMap(const std::vector<Eigen::Vector3f>& source, const LocalMap& map, const Pose& previous,
                           const Pose& predicted, const AlignmentSettings& settings) {
  AlignmentResult result;
  result.motion = predicted;
  for (int iteration = 1; iteration <= settings.max_iterations; ++iteration) {
    const NormalEquations eq = buildNormalEquations(source, map, previous * result.motion, settings);
    result.iterations = iteration;
    result.correspondences = eq.correspondences;
    result.mean_squared_distance =
        eq.correspondences ? eq.squared_distance_sum / static_cast<double>(eq.correspondences) : 0.0;
    // Six unknowns need at least six constraints; fewer means there is nothing to align to.
    if (eq.correspondences < 6) return result;
    const Eigen::LDLT<Matrix6d> ldlt(eq.JTJ);
    if (ldlt.info() != Eigen::Success) return result;
    const Vector6d step = ldlt.solve(-eq.JTr);
    if (!step.allFinite()) return result;
    result.motion = result.motion * se3Exp(step);
    if (step.norm() < settings.convergence_step) {
      result.converged = true;
      return result;
    }
  }
  return result;
}

}  // namespace lidarloc::odometry
