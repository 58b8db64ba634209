#pragma once
// A global start: where in the map could this scan have been taken, with no prior?
//
// The map is reduced to a 2D grid: the ground height of each cell and whether it holds
// structure just above a roof LIDAR's height (1.9-2.4 m above the ground: above most
// cars, and seen by every LIDAR preset from a few metres on). Every free 1 m cell on the
// ground is a place the vehicle could be; each place gets a range profile: per azimuth
// sector, the distance to the first structure cell (a 2D ray march through the grid, so
// what walls hide stays hidden). The scan gets the same profile from its points in that
// band, except in sectors where its top beam ends on something too near to have reached
// the band: those are unknown and left out of the comparison. Places are ranked by a rotation-invariant histogram of
// the profile, the best by the profile itself under every circular shift (which also gives the heading), in the spirit
// of Scan Context (Kim and Kim, IROS 2018) and of 2D laser place recognition. The caller verifies the best candidates
// by registration.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/geometry/pose.h"
#include "pipeline/localization/prior_map.h"
#include "pipeline/recording/point_cloud.h"

namespace lidarloc {

class GlobalSearch {
 public:
  explicit GlobalSearch(const PriorMap& map);

  struct Candidate {
    Pose pose;            // sensor pose in the map frame (height from the scan's own ground)
    double distance = 0;  // profile mismatch [m per sector]; smaller is better
  };
  // The `count` best candidates, best first. Empty when the scan has no structure in
  // the band or the map no free place.
  std::vector<Candidate> candidates(const PointCloud& scan, std::size_t count) const;
  std::size_t places() const { return places_.size(); }

 private:
  struct Place {
    float x = 0, y = 0, ground = 0;
  };
  // Per sector, the range [m] to the first structure, kProfileRange where none is hit.
  void profileAt(float x, float y, std::uint8_t* profile) const;

  float origin_x_ = 0, origin_y_ = 0;
  int width_ = 0, height_ = 0;
  std::vector<float> ground_;             // per cell, +infinity where the map has no point
  std::vector<unsigned char> structure_;  // per cell
  std::vector<Place> places_;
  std::vector<std::uint8_t> profiles_;  // per place, its profile
  std::vector<float> histograms_;       // per place, the histogram of its profile
};

}  // namespace lidarloc
