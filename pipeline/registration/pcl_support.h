#pragma once
// Plumbing shared by the PCL-based methods. Includes PCL headers: include it only from
// the .cpp files that implement those methods (pcl_icp.cpp, pcl_gicp_ndt.cpp).
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/geometry/pose.h"
#include "pipeline/registration/registration.h"

namespace lidarloc::pcl_support {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// PCL calls its registrations' "visualizer" once per iteration: the one place inside
// a long align() (a user may ask for millions of iterations) where Ctrl-C can be
// noticed. Set it as update_visualizer_.
template <typename PointT>
auto interruptCheck() {
  return [](const pcl::PointCloud<PointT>&, const pcl::Indices&, const pcl::PointCloud<PointT>&, const pcl::Indices&) {
    throwIfInterrupted();
  };
}

// The points of scan whose range lies in [min_range, max_range]; max_range 0 means
// no upper limit.
Cloud::Ptr toPclCloud(const PointCloud& scan, double min_range = 0, double max_range = 0);

// PCL's VoxelGrid (one centroid per occupied leaf); leaf <= 0 returns the input.
// PCL silently returns the input unfiltered when the leaf is so small that its voxel
// indices would overflow; that throws Error here instead.
Cloud::Ptr voxelDownsample(const Cloud::ConstPtr& cloud, double leaf, const std::string& method);

// PCL prints its registration failures ("Not enough correspondences found") to the
// console; our methods report them per frame instead, so PCL is kept quiet.
void quietPclConsole();

Pose poseFromMatrix(const Eigen::Matrix4f& matrix);
Eigen::Matrix4f matrixFromPose(const Pose& pose);

// The inlier measure reported by every PCL method: the source, moved by
// source_to_target, against its nearest neighbours in the target. Inliers lie within
// inlier_distance; fitness is their mean squared distance. Measured on at most
// kFitSamples evenly spaced source points: PCL's FLANN search opens an OpenMP region
// per query, which costs more than the query itself, and a few thousand points pin
// the ratio down to about a percent.
constexpr std::size_t kFitSamples = 4000;

struct FitMeasure {
  double fitness = 0;
  double inlier_ratio = 0;
};

template <class PointT>
FitMeasure measureFit(const pcl::PointCloud<PointT>& source, const pcl::search::KdTree<PointT>& target_tree,
                      const Eigen::Matrix4f& source_to_target, double inlier_distance) {
  FitMeasure fit;
  if (source.empty() || !source_to_target.allFinite()) {
    fit.fitness = std::numeric_limits<double>::quiet_NaN();
    return fit;
  }
  const double max_sq = inlier_distance * inlier_distance;
  pcl::Indices index(1);
  std::vector<float> sq_distance(1);
  const std::size_t stride = (source.size() + kFitSamples - 1) / kFitSamples;
  std::size_t inliers = 0, samples = 0;
  double sum_sq = 0;
  for (std::size_t i = 0; i < source.size(); i += stride, ++samples) {
    const PointT& p = source[i];
    PointT moved = p;
    moved.getVector3fMap() =
        source_to_target.topLeftCorner<3, 3>() * p.getVector3fMap() + source_to_target.topRightCorner<3, 1>();
    if (target_tree.nearestKSearch(moved, 1, index, sq_distance) == 1 && sq_distance[0] <= max_sq) {
      ++inliers;
      sum_sq += sq_distance[0];
    }
  }
  fit.inlier_ratio = static_cast<double>(inliers) / static_cast<double>(samples);
  fit.fitness = inliers ? sum_sq / static_cast<double>(inliers) : 0.0;
  return fit;
}

// The bookkeeping every scan-to-scan method shares: the previous scan in its prepared
// form (filtered clouds, search structures), the scan that estimate() prepared last
// (promoted by commit(), so that each scan is prepared exactly once), and the last
// committed motion, which is the constant-velocity initial guess.
template <class Prepared>
class ScanToScanRegistration : public Registration {
 public:
  std::string name() const override { return name_; }
  nlohmann::json parameters() const override { return parameters_; }

  FrameRegistration estimate(const PointCloud& scan, double /*timestamp*/) override {
    pending_ = prepare(scan);
    FrameRegistration result;
    result.points_in = scan.size();
    result.points_used = pointsUsed(*pending_);
    if (!previous_) {
      // The first scan is the reference frame: identity, nothing to register.
      result.converged = true;
      return result;
    }
    // Too few points cannot constrain a rigid motion: an unconverged identity.
    if (result.points_used < minimumPoints() || pointsUsed(*previous_) < minimumPoints()) return result;
    align(*previous_, *pending_, use_motion_guess_ ? last_motion_ : Pose::Identity(), result);
    return result;
  }

  void commit(const Pose& motion) override {
    if (!pending_) throw Error(name_ + ": commit() called without a preceding estimate()");
    previous_ = std::move(pending_);
    last_motion_ = motion;
  }

 protected:
  ScanToScanRegistration(std::string name, nlohmann::json parameters, bool use_motion_guess)
      : name_(std::move(name)), parameters_(std::move(parameters)), use_motion_guess_(use_motion_guess) {
    quietPclConsole();
  }

  virtual std::unique_ptr<Prepared> prepare(const PointCloud& scan) = 0;
  virtual std::size_t pointsUsed(const Prepared& scan) const = 0;
  virtual std::size_t minimumPoints() const { return 50; }
  // Fills motion (T_prev_curr), fitness, inlier_ratio, iterations and converged.
  virtual void align(Prepared& previous, Prepared& current, const Pose& guess, FrameRegistration& result) = 0;

 private:
  std::string name_;
  nlohmann::json parameters_;
  bool use_motion_guess_;
  std::unique_ptr<Prepared> previous_;
  std::unique_ptr<Prepared> pending_;
  Pose last_motion_ = Pose::Identity();
};

}  // namespace lidarloc::pcl_support
