// The ICP variants: the thesis' ICP (on full scans, and after a VoxelGrid) and PCL's
// point-to-point and point-to-plane ICP set up for 10 Hz urban sweeps.
#include <pcl/features/normal_3d_omp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>

#include <type_traits>

#include "pipeline/registration/parameters.h"
#include "pipeline/registration/pcl_methods.h"
#include "pipeline/registration/pcl_support.h"

namespace lidarloc {
namespace {
using namespace pcl_support;

struct IcpSettings {
  double min_range = 0, max_range = 0;        // crop [m]; max 0 = none
  double source_voxel = 0, target_voxel = 0;  // VoxelGrid leaves [m]; 0 = full scan
  double max_correspondence_distance = 0;
  double inlier_distance = 0;  // of the fitness measure
  int max_iterations = 0;
  double transformation_epsilon = 0;
  double euclidean_fitness_epsilon = 0;
  bool motion_guess = false;
  // The thesis registered the previous scan (source) onto the current one (target)
  // and kept that direction in its result files.
  bool previous_onto_current = false;
  int normal_neighbors = 0;  // point-to-plane only
  int normal_threads = 0;
};

void readIcpCore(const ParameterReader& p, IcpSettings& s) {
  s.max_correspondence_distance = p.positive("max_correspondence_distance");
  s.inlier_distance = s.max_correspondence_distance;
  s.max_iterations = p.integer("max_iterations", 1);
  s.transformation_epsilon = p.positive("transformation_epsilon", true);
  s.euclidean_fitness_epsilon = p.number("euclidean_fitness_epsilon");
  s.motion_guess = p.choice("initial_guess", {"identity", "previous-motion"}) == "previous-motion";
}

void readCropAndVoxels(const ParameterReader& p, IcpSettings& s) {
  s.min_range = p.positive("min_range", true);
  s.max_range = p.positive("max_range", true);
  s.source_voxel = p.positive("source_voxel_size", true);
  s.target_voxel = p.positive("target_voxel_size", true);
  s.inlier_distance = p.positive("inlier_distance");
}

// PCL's ICP with its iteration count exposed (nr_iterations_ is protected), stopping
// on Ctrl-C between iterations.
template <class PointT>
class CountingIcp : public pcl::IterativeClosestPoint<PointT, PointT> {
 public:
  CountingIcp() { this->update_visualizer_ = interruptCheck<PointT>(); }
  int iterations() const { return this->nr_iterations_; }
};

// hasConverged() is also true when ICP merely ran out of iterations; only these
// states of the convergence criteria mean that one of them was actually met.
template <class PointT>
bool criterionMet(CountingIcp<PointT>& icp) {
  using Criteria = pcl::registration::DefaultConvergenceCriteria<float>;
  const auto state = icp.getConvergeCriteria()->getConvergenceState();
  return icp.hasConverged() &&
         (state == Criteria::CONVERGENCE_CRITERIA_TRANSFORM || state == Criteria::CONVERGENCE_CRITERIA_ABS_MSE ||
          state == Criteria::CONVERGENCE_CRITERIA_REL_MSE);
}

template <class PointT>
struct IcpScan {
  typename pcl::PointCloud<PointT>::Ptr source;  // registered against the previous scan
  typename pcl::PointCloud<PointT>::Ptr target;  // what the next scan registers against
  typename pcl::search::KdTree<PointT>::Ptr target_tree;
};

template <class PointT>
typename pcl::PointCloud<PointT>::Ptr convertCloud(const Cloud::Ptr& xyz) {
  if constexpr (std::is_same_v<PointT, pcl::PointXYZ>) {
    return xyz;
  } else {
    typename pcl::PointCloud<PointT>::Ptr out(new pcl::PointCloud<PointT>);
    out->resize(xyz->size());
    for (std::size_t i = 0; i < xyz->size(); ++i) {
      (*out)[i].getVector3fMap() = (*xyz)[i].getVector3fMap();
      (*out)[i].getNormalVector3fMap().setZero();
    }
    return out;
  }
}

// PointT is pcl::PointXYZ for point-to-point ICP, pcl::PointNormal for point-to-plane.
template <class PointT>
class IcpMethod final : public ScanToScanRegistration<IcpScan<PointT>> {
  static constexpr bool kPointToPlane = std::is_same_v<PointT, pcl::PointNormal>;
  using Base = ScanToScanRegistration<IcpScan<PointT>>;

 public:
  IcpMethod(std::string name, nlohmann::json params, IcpSettings settings)
      : Base(std::move(name), std::move(params), settings.motion_guess), s_(settings) {}

 private:
  // A fresh ICP per pair, as a script registering one pair at a time gets: PCL's
  // convergence criteria keep the previous run's error, which would let a reused
  // object stop after its first iteration.
  void configure(CountingIcp<PointT>& icp) const {
    icp.setMaxCorrespondenceDistance(s_.max_correspondence_distance);
    icp.setMaximumIterations(s_.max_iterations);
    icp.setTransformationEpsilon(s_.transformation_epsilon);
    icp.setEuclideanFitnessEpsilon(s_.euclidean_fitness_epsilon);
    if constexpr (kPointToPlane)
      icp.setTransformationEstimation(
          pcl::make_shared<pcl::registration::TransformationEstimationPointToPlaneLLS<PointT, PointT, float>>());
  }

  std::unique_ptr<IcpScan<PointT>> prepare(const PointCloud& scan) override {
    auto prepared = std::make_unique<IcpScan<PointT>>();
    const Cloud::Ptr cropped = toPclCloud(scan, s_.min_range, s_.max_range);
    const Cloud::Ptr source = voxelDownsample(cropped, s_.source_voxel, this->name());
    prepared->source = convertCloud<PointT>(source);
    prepared->target = s_.target_voxel == s_.source_voxel
                           ? prepared->source
                           : convertCloud<PointT>(voxelDownsample(cropped, s_.target_voxel, this->name()));
    prepared->target_tree.reset(new pcl::search::KdTree<PointT>);
    if (prepared->target->empty()) return prepared;
    prepared->target_tree->setInputCloud(prepared->target);
    if constexpr (kPointToPlane) estimateNormals(*prepared);
    return prepared;
  }

  // Normals of the target points from their nearest neighbours; the rare point
  // without a defined normal is dropped (it would poison the point-to-plane system).
  void estimateNormals(IcpScan<PointT>& scan) const {
    pcl::NormalEstimationOMP<PointT, pcl::Normal> estimation(static_cast<unsigned>(s_.normal_threads));
    estimation.setInputCloud(scan.target);
    estimation.setSearchMethod(scan.target_tree);
    estimation.setKSearch(s_.normal_neighbors);
    pcl::PointCloud<pcl::Normal> normals;
    estimation.compute(normals);
    bool all_defined = true;
    for (std::size_t i = 0; i < normals.size(); ++i) {
      (*scan.target)[i].getNormalVector3fMap() = normals[i].getNormalVector3fMap();
      all_defined = all_defined && normals[i].getNormalVector3fMap().allFinite();
    }
    if (all_defined) return;
    typename pcl::PointCloud<PointT>::Ptr defined(new pcl::PointCloud<PointT>);
    for (const PointT& p : scan.target->points)
      if (p.getNormalVector3fMap().allFinite()) defined->push_back(p);
    if (scan.source == scan.target) scan.source = defined;
    scan.target = defined;
    scan.target_tree->setInputCloud(scan.target);
  }

  std::size_t pointsUsed(const IcpScan<PointT>& scan) const override { return scan.source->size(); }

  void align(IcpScan<PointT>& previous, IcpScan<PointT>& current, const Pose& guess,
             FrameRegistration& result) override {
    const bool reverse = s_.previous_onto_current;
    const auto& source = reverse ? previous.source : current.source;
    const IcpScan<PointT>& target = reverse ? current : previous;
    CountingIcp<PointT> icp;
    configure(icp);
    icp.setInputSource(source);
    icp.setInputTarget(target.target);
    icp.setSearchMethodTarget(target.target_tree, true);
    pcl::PointCloud<PointT> aligned;
    icp.align(aligned, matrixFromPose(reverse ? Pose(guess.inverse()) : guess));
    const Eigen::Matrix4f transform = icp.getFinalTransformation();
    const FitMeasure fit = measureFit(*source, *target.target_tree, transform, s_.inlier_distance);
    const Pose source_to_target = poseFromMatrix(transform);
    result.motion = reverse ? Pose(source_to_target.inverse()) : source_to_target;
    result.fitness = fit.fitness;
    result.inlier_ratio = fit.inlier_ratio;
    result.iterations = icp.iterations();
    result.converged = criterionMet(icp);
  }

  IcpSettings s_;
};

// An ICP variant: the core ICP parameters, then those the variant reads itself.
template <class PointT, class ReadVariant>
std::unique_ptr<Registration> makeIcp(const char* name, const nlohmann::json& params, ReadVariant readVariant) {
  const ParameterReader p(name, params);
  IcpSettings s;
  readIcpCore(p, s);
  readVariant(p, s);
  return std::make_unique<IcpMethod<PointT>>(name, params, s);
}

}  // namespace

std::unique_ptr<Registration> createThesisIcp(const nlohmann::json& params) {
  return makeIcp<pcl::PointXYZ>("thesis-icp", params,
                                [](const ParameterReader&, IcpSettings& s) { s.previous_onto_current = true; });
}

std::unique_ptr<Registration> createThesisVoxelIcp(const nlohmann::json& params) {
  return makeIcp<pcl::PointXYZ>("thesis-voxel-icp", params, [](const ParameterReader& p, IcpSettings& s) {
    s.source_voxel = s.target_voxel = p.positive("voxel_size");
    s.previous_onto_current = true;
  });
}

std::unique_ptr<Registration> createPclIcp(const nlohmann::json& params) {
  return makeIcp<pcl::PointXYZ>("pcl-icp", params, readCropAndVoxels);
}

std::unique_ptr<Registration> createPclIcpPlane(const nlohmann::json& params) {
  return makeIcp<pcl::PointNormal>("pcl-icp-plane", params, [](const ParameterReader& p, IcpSettings& s) {
    readCropAndVoxels(p, s);
    s.normal_neighbors = p.integer("normal_neighbors", 3);
    s.normal_threads = p.integer("normal_threads");
  });
}

}  // namespace lidarloc
