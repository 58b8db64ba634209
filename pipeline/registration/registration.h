#pragma once
// The interface every registration method implements, scan-to-scan (PCL) or
// scan-to-map (lidarloc's odometry). Kept free of PCL headers on purpose: include
// PCL only in the .cpp files that implement a method.
//
// Motion convention: T_prev_curr, the current sensor pose expressed in the previous
// sensor frame, so that P_curr = P_prev * motion.
#include <cstddef>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/recording/point_cloud.h"

namespace lidarloc {

struct FrameRegistration {
  Pose motion = Pose::Identity();  // T_prev_curr estimated by the method
  double fitness = 0;              // mean squared distance of inlier correspondences [m^2]
  double inlier_ratio = 0;         // inlier correspondences / points used, in [0, 1]
  int iterations = 0;
  bool converged = false;       // true only if a convergence criterion was met
  std::size_t points_in = 0;    // points of the scan as read
  std::size_t points_used = 0;  // after filtering / downsampling
  // Wall time [ms]: of estimate(), where the method measures it; the runner replaces it
  // with estimate() + commit() as it measured them (frames.csv, run.json).
  double time_ms = 0;
  // Where the accepted alignment started, for methods that try several starts
  // ("prediction", "zero motion", "wide basin", "yaw +30", ...); empty for the others.
  std::string start;
};

class Registration {
 public:
  virtual ~Registration() = default;
  virtual std::string name() const = 0;
  // Every parameter with its value, for run.json.
  virtual nlohmann::json parameters() const = 0;

  // Estimates the motion from the previous scan to this one. The first scan of a
  // sequence returns identity. Does not change the method's state.
  virtual FrameRegistration estimate(const PointCloud& scan, double timestamp) = 0;
  // Accepts the motion the runner settled on for the scan last passed to estimate()
  // (the estimate itself, or a fallback prediction when it was rejected) and updates
  // the method's state (previous scan, local map, velocity model).
  virtual void commit(const Pose& motion) = 0;
};

}  // namespace lidarloc
