// PCL's Generalized-ICP and Normal Distributions Transform, scan-to-scan, with the
// per-scan work (covariances, NDT cells, search trees) done once per scan: a scan is
// prepared as the source of one pair and reused as the target of the next.
#include <pcl/registration/gicp.h>
#include <pcl/registration/ndt.h>

#include "pipeline/registration/parameters.h"
#include "pipeline/registration/pcl_methods.h"
#include "pipeline/registration/pcl_support.h"

namespace lidarloc {
namespace {
using namespace pcl_support;
using Point = pcl::PointXYZ;
using Tree = pcl::search::KdTree<Point>;

bool motionGuess(const ParameterReader& p) {
  return p.choice("initial_guess", {"identity", "previous-motion"}) == "previous-motion";
}

// ---------------------------------------------------------------- GICP
// PCL's GICP with what it keeps protected: the iteration count, and the covariance
// computation (so that each scan's covariances are computed once).
class InstrumentedGicp : public pcl::GeneralizedIterativeClosestPoint<Point, Point> {
 public:
  InstrumentedGicp() { update_visualizer_ = interruptCheck<Point>(); }
  using pcl::GeneralizedIterativeClosestPoint<Point, Point>::computeCovariances;
  int iterations() const { return nr_iterations_; }
};

struct GicpScan {
  Cloud::Ptr cloud;
  Tree::Ptr tree{new Tree};
  InstrumentedGicp::MatricesVectorPtr covariances{new InstrumentedGicp::MatricesVector};
};

class GicpMethod final : public ScanToScanRegistration<GicpScan> {
 public:
  explicit GicpMethod(const nlohmann::json& params)
      : ScanToScanRegistration("pcl-gicp", params, motionGuess(ParameterReader("pcl-gicp", params))) {
    const ParameterReader p("pcl-gicp", params);
    min_range_ = p.positive("min_range", true);
    max_range_ = p.positive("max_range", true);
    voxel_ = p.positive("voxel_size", true);
    inlier_distance_ = p.positive("inlier_distance");
    gicp_.setMaxCorrespondenceDistance(p.positive("max_correspondence_distance"));
    gicp_.setMaximumIterations(p.integer("max_iterations", 1));
    gicp_.setTransformationEpsilon(p.positive("transformation_epsilon"));
    gicp_.setRotationEpsilon(p.positive("rotation_epsilon"));
    gicp_.setCorrespondenceRandomness(p.integer("covariance_neighbors", 3));
    gicp_.setMaximumOptimizerIterations(p.integer("max_optimizer_iterations", 1));
  }

 private:
  std::unique_ptr<GicpScan> prepare(const PointCloud& scan) override {
    auto prepared = std::make_unique<GicpScan>();
    prepared->cloud = voxelDownsample(toPclCloud(scan, min_range_, max_range_), voxel_, name());
    if (prepared->cloud->size() < minimumPoints()) return prepared;
    prepared->tree->setInputCloud(prepared->cloud);
    gicp_.computeCovariances<Point>(prepared->cloud, prepared->tree, *prepared->covariances);
    return prepared;
  }

  std::size_t pointsUsed(const GicpScan& scan) const override { return scan.cloud->size(); }
  std::size_t minimumPoints() const override {
    return std::max<std::size_t>(ScanToScanRegistration::minimumPoints(), gicp_.getCorrespondenceRandomness() + 1);
  }

  void align(GicpScan& previous, GicpScan& current, const Pose& guess, FrameRegistration& result) override {
    // Setting a cloud drops its covariances, so the cached ones are set after it.
    gicp_.setInputSource(current.cloud);
    gicp_.setSourceCovariances(current.covariances);
    gicp_.setSearchMethodSource(current.tree, true);
    gicp_.setInputTarget(previous.cloud);
    gicp_.setTargetCovariances(previous.covariances);
    gicp_.setSearchMethodTarget(previous.tree, true);
    Cloud aligned;
    gicp_.align(aligned, matrixFromPose(guess));
    const Eigen::Matrix4f transform = gicp_.getFinalTransformation();
    const FitMeasure fit = measureFit(*current.cloud, *previous.tree, transform, inlier_distance_);
    result.motion = poseFromMatrix(transform);
    result.fitness = fit.fitness;
    result.inlier_ratio = fit.inlier_ratio;
    result.iterations = gicp_.iterations();
    // PCL's GICP stops with converged set at max_iterations too, and does not keep
    // the last step: stopping before the limit is the only sure sign that its
    // transformation-change criterion was met.
    result.converged = gicp_.hasConverged() && result.iterations < gicp_.getMaximumIterations();
  }

  double min_range_ = 0, max_range_ = 0, voxel_ = 0, inlier_distance_ = 0;
  InstrumentedGicp gicp_;
};

// ---------------------------------------------------------------- NDT
// PCL's NDT with a check of its own stopping thresholds on the last Newton step
// (PCL sets converged_ when it merely hits max_iterations as well).
class InstrumentedNdt : public pcl::NormalDistributionsTransform<Point, Point> {
 public:
  InstrumentedNdt() { update_visualizer_ = interruptCheck<Point>(); }
  bool lastStepMetCriteria() const {
    const double cos_angle = 0.5 * (transformation_.block<3, 3>(0, 0).trace() - 1);
    const double translation_sq = transformation_.block<3, 1>(0, 3).squaredNorm();
    const bool translation_set = transformation_epsilon_ > 0;
    const bool rotation_set = transformation_rotation_epsilon_ > 0;
    return (translation_set || rotation_set) && (!translation_set || translation_sq <= transformation_epsilon_) &&
           (!rotation_set || cos_angle >= transformation_rotation_epsilon_);
  }
};

struct NdtSettings {
  double min_range = 0, max_range = 0, source_voxel = 0, target_voxel = 0;
  double resolution = 0, step_size = 0, outlier_ratio = 0, transformation_epsilon = 0, inlier_distance = 0;
  int max_iterations = 0;
};

struct NdtScan {
  Cloud::Ptr source;
  Cloud::Ptr target;
  Tree::Ptr target_tree{new Tree};
  // Holds this scan's NDT cells (built once, when the scan is set as target).
  std::unique_ptr<InstrumentedNdt> ndt;
};

class NdtMethod final : public ScanToScanRegistration<NdtScan> {
 public:
  explicit NdtMethod(const nlohmann::json& params)
      : ScanToScanRegistration("pcl-ndt", params, motionGuess(ParameterReader("pcl-ndt", params))) {
    const ParameterReader p("pcl-ndt", params);
    s_.min_range = p.positive("min_range", true);
    s_.max_range = p.positive("max_range", true);
    s_.source_voxel = p.positive("source_voxel_size", true);
    s_.target_voxel = p.positive("target_voxel_size", true);
    s_.resolution = p.positive("resolution");
    s_.step_size = p.positive("step_size");
    s_.outlier_ratio = p.number("outlier_ratio");
    if (!(s_.outlier_ratio > 0 && s_.outlier_ratio < 1)) throw Error("pcl-ndt.outlier_ratio must lie in (0, 1)");
    s_.transformation_epsilon = p.positive("transformation_epsilon");
    s_.max_iterations = p.integer("max_iterations", 1);
    s_.inlier_distance = p.positive("inlier_distance");
  }

 private:
  std::unique_ptr<NdtScan> prepare(const PointCloud& scan) override {
    auto prepared = std::make_unique<NdtScan>();
    const Cloud::Ptr cropped = toPclCloud(scan, s_.min_range, s_.max_range);
    prepared->source = voxelDownsample(cropped, s_.source_voxel, name());
    prepared->target =
        s_.target_voxel == s_.source_voxel ? prepared->source : voxelDownsample(cropped, s_.target_voxel, name());
    if (prepared->target->size() < minimumPoints()) return prepared;
    prepared->target_tree->setInputCloud(prepared->target);
    prepared->ndt = std::make_unique<InstrumentedNdt>();
    prepared->ndt->setResolution(static_cast<float>(s_.resolution));
    prepared->ndt->setStepSize(s_.step_size);
    prepared->ndt->setOulierRatio(s_.outlier_ratio);  // sic: PCL 1.13 spells it so
    prepared->ndt->setTransformationEpsilon(s_.transformation_epsilon);
    prepared->ndt->setMaximumIterations(s_.max_iterations);
    prepared->ndt->setInputTarget(prepared->target);
    return prepared;
  }

  std::size_t pointsUsed(const NdtScan& scan) const override { return scan.source->size(); }

  void align(NdtScan& previous, NdtScan& current, const Pose& guess, FrameRegistration& result) override {
    if (!previous.ndt) return;  // too few target points for NDT cells: unconverged
    InstrumentedNdt& ndt = *previous.ndt;
    ndt.setInputSource(current.source);
    Cloud aligned;
    ndt.align(aligned, matrixFromPose(guess));
    const Eigen::Matrix4f transform = ndt.getFinalTransformation();
    const FitMeasure fit = measureFit(*current.source, *previous.target_tree, transform, s_.inlier_distance);
    result.motion = poseFromMatrix(transform);
    result.fitness = fit.fitness;
    result.inlier_ratio = fit.inlier_ratio;
    result.iterations = ndt.getFinalNumIteration();
    result.converged = ndt.hasConverged() && ndt.lastStepMetCriteria();
  }

  NdtSettings s_;
};

}  // namespace

std::unique_ptr<Registration> createPclGicp(const nlohmann::json& params) {
  return std::make_unique<GicpMethod>(params);
}

std::unique_ptr<Registration> createPclNdt(const nlohmann::json& params) { return std::make_unique<NdtMethod>(params); }

}  // namespace lidarloc
