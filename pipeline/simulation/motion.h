#pragma once
// Longitudinal driving of all vehicles together: each follows its route with the
// Intelligent Driver Model (IDM), towards a desired speed that respects the speed
// limit and the curvature ahead, keeping its distance to vehicles in front, halting
// at stops and at the end of its route. Agent 0 (the ego vehicle) has right of way
// where two vehicles would otherwise wait for each other.
#include <cstddef>
#include <vector>

#include "pipeline/simulation/route.h"

namespace lidarloc::sim {

struct Driver {
  Route route;
  double speed_limit = 13.9;  // m/s
  double start_s = 0, start_speed = 0;
  double length = 4.7;  // vehicle length, for gaps
  double max_acceleration = 1.5, comfortable_deceleration = 2.0, max_lateral_acceleration = 2.0;
  double time_headway = 1.3, min_gap = 2.0;
};

// One vehicle's distance along its route over time, sampled every dt and integrated
// with constant acceleration in between (continuous position and speed).
class Motion {
 public:
  Motion(double dt, std::vector<double> distance, std::vector<double> speed);
  double distanceAt(double t) const;
  double speedAt(double t) const;
  double duration() const { return dt_ * static_cast<double>(distance_.size() - 1); }

 private:
  double dt_;
  std::vector<double> distance_, speed_;
};

struct DrivingResult {
  std::vector<Motion> motions;  // one per driver, same order
  double ego_finished_at = -1;  // when agent 0 halted for good at its route's end; -1 if it did not
};

// Simulates until `duration` seconds, or, with until_ego_finishes, until agent 0 has
// stopped at the end of its route (at most `duration`).
DrivingResult simulateDriving(const std::vector<Driver>& drivers, double duration, bool until_ego_finishes);

}  // namespace lidarloc::sim
