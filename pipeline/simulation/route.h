#pragma once
// Drivable paths through the road grid: lane centre lines joined by smooth 90-degree
// turns at intersections, and random routes that a vehicle follows.
#include <Eigen/Core>
#include <vector>

#include "pipeline/simulation/random.h"
#include "pipeline/simulation/town.h"

namespace lidarloc::sim {

struct PathPoint {
  Eigen::Vector2d position;
  double heading = 0;    // radians, counter-clockwise from +x
  double curvature = 0;  // 1/m, positive turning left
};

// Straight pieces and turns. A turn's curvature rises and falls as sin^2 along its
// length, so heading and yaw rate are continuous (no jerk in the steering).
class Path {
 public:
  Path(const Eigen::Vector2d& start, double heading);

  // Goes straight ahead by `length` metres.
  void straight(double length);
  // Turns by 90 degrees (+1 left, -1 right), ending `tangent_length` past the corner
  // where the incoming and outgoing lines cross, which is `tangent_length` ahead.
  void turn(double tangent_length, int direction);

  double length() const { return length_; }
  const Eigen::Vector2d& end() const { return end_; }
  double endHeading() const { return end_heading_; }
  // The point at arc length s (clamped to the path).
  PathPoint at(double s) const;

 private:
  struct Piece {
    double s0, length;
    Eigen::Vector2d start;
    double heading;
    int turn;      // 0 straight, +1 left, -1 right
    double scale;  // turns: length of the unit shape
  };
  std::vector<Piece> pieces_;
  Eigen::Vector2d end_;
  double end_heading_;
  double length_ = 0;
};

struct Stop {
  double s;        // arc length where the vehicle's centre halts
  double seconds;  // how long it waits
};

struct Route {
  Path path{Eigen::Vector2d::Zero(), 0.0};
  std::vector<Stop> stops;  // by increasing s
};

struct RouteRequest {
  double min_length = 500;  // metres
  int lane = -1;            // driving lane (0 innermost); -1 the rightmost lane of each road
  double turn_rate = 0.5;
  double stop_rate = 0.25;
  double stop_seconds_min = 1, stop_seconds_max = 3;
  double vehicle_length = 4.7;
  // A closed loop instead of a random drive: right turns around a rectangle of
  // loop_columns x loop_rows blocks, lap after lap, from a start on its edge with the
  // blocks on the right (randomLoopStart). 0 x 0: a random route.
  int loop_columns = 0, loop_rows = 0;
};

// A start on the grid: on the edge from intersection (column, row) in direction
// `heading_index` (0 east, 1 north, 2 west, 3 south), a fraction of the way along.
struct GridStart {
  int column = 0, row = 0;
  int heading_index = 0;
  double fraction = 0.5;
  int loop_edge = 0;  // on a loop: which edge of its first side, 0 at the corner behind
};

// A uniformly random start on the grid's edges. Where the town has hills, starts near
// a hill are favoured so that routes climb (z and pitch change).
GridStart randomStart(const Town& town, Rng& rng);
// A start on the northern edge of a random rectangle of columns x rows blocks, heading
// east (the blocks on its right). Throws std::invalid_argument when the grid has fewer
// blocks than that.
GridStart randomLoopStart(const Town& town, int columns, int rows, Rng& rng);
// A drive from `start`, at least min_length long, turning at intersections (at random,
// or around the request's loop) and ending before one.
Route planRoute(const Town& town, const GridStart& start, const RouteRequest& request, Rng& rng);

}  // namespace lidarloc::sim
