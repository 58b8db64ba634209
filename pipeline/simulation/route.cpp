#include "pipeline/simulation/route.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "pipeline/common/atomic_output.h"

namespace lidarloc::sim {
using Eigen::Vector2d;

namespace {

// The unit left turn: arc length 1, heading theta(u) = pi/2 (u - sin(2 pi u) / (2 pi)),
// so curvature pi sin^2(pi u) starts and ends at zero. Positions are tabulated once
// and interpolated with their exact tangents (cubic Hermite).
class UnitTurn {
 public:
  static const UnitTurn& get() {
    static const UnitTurn instance;
    return instance;
  }

  static double heading(double u) { return 0.5 * M_PI * (u - std::sin(2 * M_PI * u) / (2 * M_PI)); }
  static double curvature(double u) {
    const double s = std::sin(M_PI * u);
    return M_PI * s * s;
  }
  // Distance from the start to the corner (equal to the corner-to-end distance).
  double tangentLength() const { return points_.back().x(); }

  Vector2d position(double u) const {
    u = std::clamp(u, 0.0, 1.0);
    const double x = u * kIntervals;
    const int i = std::min(static_cast<int>(x), kIntervals - 1);
    const double t = x - i, h = 1.0 / kIntervals;
    const double t2 = t * t, t3 = t2 * t;
    const Vector2d d0 = tangent(static_cast<double>(i) / kIntervals),
                   d1 = tangent(static_cast<double>(i + 1) / kIntervals);
    return (2 * t3 - 3 * t2 + 1) * points_[i] + (t3 - 2 * t2 + t) * h * d0 + (-2 * t3 + 3 * t2) * points_[i + 1] +
           (t3 - t2) * h * d1;
  }

 private:
  static constexpr int kIntervals = 512;
  static Vector2d tangent(double u) { return {std::cos(heading(u)), std::sin(heading(u))}; }

  UnitTurn() {
    points_[0] = Vector2d::Zero();
    // Simpson's rule on each interval: the table is exact to ~1e-12.
    for (int i = 0; i < kIntervals; ++i) {
      const double a = static_cast<double>(i) / kIntervals, b = static_cast<double>(i + 1) / kIntervals;
      points_[i + 1] = points_[i] + (b - a) / 6 * (tangent(a) + 4 * tangent(0.5 * (a + b)) + tangent(b));
    }
  }
  std::array<Vector2d, kIntervals + 1> points_;
};

Vector2d direction(double heading) { return {std::cos(heading), std::sin(heading)}; }
Vector2d rightOf(const Vector2d& d) { return {d.y(), -d.x()}; }

const std::array<Eigen::Vector2i, 4> kSteps = {Eigen::Vector2i(1, 0), Eigen::Vector2i(0, 1), Eigen::Vector2i(-1, 0),
                                               Eigen::Vector2i(0, -1)};

Vector2d stepDirection(int heading_index) { return kSteps[heading_index].cast<double>(); }

bool onGrid(const RoadGrid& grid, const Eigen::Vector2i& node) {
  return node.x() >= 0 && node.y() >= 0 && node.x() < static_cast<int>(grid.columns.size()) &&
         node.y() < static_cast<int>(grid.rows.size());
}

// The road a vehicle drives on when it leaves `node` heading `heading_index`.
const RoadLine& roadAlong(const RoadGrid& grid, const Eigen::Vector2i& node, int heading_index) {
  return heading_index % 2 == 0 ? grid.rows[node.y()] : grid.columns[node.x()];
}

double laneOffsetOn(const RoadLine& road, int lane) {
  const int l = lane < 0 ? road.lanes_per_direction - 1 : std::min(lane, road.lanes_per_direction - 1);
  return road.laneOffset(l);
}

}  // namespace

Path::Path(const Vector2d& start, double heading) : end_(start), end_heading_(heading) {}

void Path::straight(double length) {
  if (length <= 0) return;
  pieces_.push_back({length_, length, end_, end_heading_, 0, 0});
  end_ += length * direction(end_heading_);
  length_ += length;
}

void Path::turn(double tangent_length, int dir) {
  const UnitTurn& unit = UnitTurn::get();
  const double scale = tangent_length / unit.tangentLength();
  pieces_.push_back({length_, scale, end_, end_heading_, dir, scale});
  const Vector2d local = scale * unit.position(1.0);
  const Vector2d d = direction(end_heading_);
  end_ += local.x() * d + dir * local.y() * Vector2d(-d.y(), d.x());
  end_heading_ += dir * 0.5 * M_PI;
  length_ += scale;
}

PathPoint Path::at(double s) const {
  PathPoint p;
  if (pieces_.empty()) {
    p.position = end_;
    p.heading = end_heading_;
    return p;
  }
  s = std::clamp(s, 0.0, length_);
  auto it =
      std::upper_bound(pieces_.begin(), pieces_.end(), s, [](double v, const Piece& piece) { return v < piece.s0; });
  const Piece& piece = *std::prev(it == pieces_.begin() ? std::next(it) : it);
  const double local_s = std::clamp(s - piece.s0, 0.0, piece.length);
  const Vector2d d = direction(piece.heading);
  if (piece.turn == 0) {
    p.position = piece.start + local_s * d;
    p.heading = piece.heading;
    return p;
  }
  const double u = local_s / piece.scale;
  const Vector2d local = piece.scale * UnitTurn::get().position(u);
  p.position = piece.start + local.x() * d + piece.turn * local.y() * Vector2d(-d.y(), d.x());
  p.heading = piece.heading + piece.turn * UnitTurn::heading(u);
  p.curvature = piece.turn * UnitTurn::curvature(u) / piece.scale;
  return p;
}

GridStart randomStart(const Town& town, Rng& rng) {
  const RoadGrid& grid = town.roads();
  const int columns = static_cast<int>(grid.columns.size()), rows = static_cast<int>(grid.rows.size());
  // Weight each directed edge by how much it lies on a hill.
  struct Candidate {
    GridStart start;
    double weight;
  };
  std::vector<Candidate> candidates;
  double total = 0;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i)
      for (int h = 0; h < 4; ++h) {
        const Eigen::Vector2i to = Eigen::Vector2i(i, j) + kSteps[h];
        if (!onGrid(grid, to)) continue;
        const Vector2d mid = 0.5 * (grid.intersection(i, j) + grid.intersection(to.x(), to.y()));
        double weight = 1.0;
        for (const Hill& hill : town.hills())
          weight += 4.0 * std::exp(-(mid - hill.centre).squaredNorm() / (2 * hill.sigma * hill.sigma));
        candidates.push_back({{i, j, h, 0.5}, weight});
        total += weight;
      }
  double pick = rng.uniform() * total;
  GridStart start = candidates.back().start;
  for (const Candidate& c : candidates) {
    if (pick < c.weight) {
      start = c.start;
      break;
    }
    pick -= c.weight;
  }
  start.fraction = rng.uniform(0.2, 0.6);
  return start;
}

GridStart randomLoopStart(const Town& town, int columns, int rows, Rng& rng) {
  const RoadGrid& grid = town.roads();
  const int blocks_x = static_cast<int>(grid.columns.size()) - 1, blocks_y = static_cast<int>(grid.rows.size()) - 1;
  if (columns < 1 || rows < 1 || columns > blocks_x || rows > blocks_y)
    throw std::invalid_argument("a loop of " + std::to_string(columns) + " x " + std::to_string(rows) +
                                " blocks does not fit the town's " + std::to_string(blocks_x) + " x " +
                                std::to_string(blocks_y) + " blocks");
  const int west = rng.below(blocks_x - columns + 1), south = rng.below(blocks_y - rows + 1);
  GridStart start;
  start.loop_edge = rng.below(columns);
  start.column = west + start.loop_edge;
  start.row = south + rows;
  start.heading_index = 0;
  start.fraction = rng.uniform(0.2, 0.6);
  return start;
}

Route planRoute(const Town& town, const GridStart& start, const RouteRequest& request, Rng& rng) {
  const RoadGrid& grid = town.roads();
  Eigen::Vector2i node(start.column, start.row);
  int heading = start.heading_index;
  if (!onGrid(grid, node) || !onGrid(grid, node + kSteps[heading]))
    throw std::invalid_argument("route start is not on an edge of the road grid");

  const Vector2d d0 = stepDirection(heading);
  const double offset0 = laneOffsetOn(roadAlong(grid, node, heading), request.lane);
  const Eigen::Vector2i next0 = node + kSteps[heading];
  const Vector2d a = grid.intersection(node.x(), node.y()), b = grid.intersection(next0.x(), next0.y());
  Route route;
  route.path = Path(a + start.fraction * (b - a) + offset0 * rightOf(d0), std::atan2(d0.y(), d0.x()));
  node = next0;

  // The crossing road's half width at `at` for a vehicle arriving with heading h.
  auto crossingHalfWidth = [&](const Eigen::Vector2i& at, int h) {
    return roadAlong(grid, at, (h + 1) % 4).halfWidth();
  };
  constexpr double kTurnLead = 2.0;  // turns begin a little before the intersection
  // A loop's sides: its blocks along the heading (even: east or west).
  const bool loop = request.loop_columns > 0 && request.loop_rows > 0;
  auto sideLength = [&](int h) { return h % 2 == 0 ? request.loop_columns : request.loop_rows; };
  int edges_on_side = start.loop_edge + 1;
  while (true) {
    throwIfInterrupted();  // long routes take a while before the first frame
    Path& path = route.path;
    const Vector2d centre = grid.intersection(node.x(), node.y());
    const Vector2d d_in = stepDirection(heading);
    const double a_in = laneOffsetOn(roadAlong(grid, node, heading), request.lane);
    const double to_centre = (centre - path.end()).dot(d_in);
    const double entry = to_centre - crossingHalfWidth(node, heading);
    if (path.length() + entry >= request.min_length) {
      // End in front of this intersection, behind its stop line.
      path.straight(entry - grid.stop_line_setback - 0.5 * request.vehicle_length);
      break;
    }
    if (rng.chance(request.stop_rate)) {
      const double stop_at = path.length() + entry - grid.stop_line_setback - 0.5 * request.vehicle_length;
      if (stop_at > path.length())
        route.stops.push_back({stop_at, rng.uniform(request.stop_seconds_min, request.stop_seconds_max)});
    }
    // Choose straight on, left or right, among the ways the grid allows; a loop turns
    // right at its corners.
    int turn = 0;
    if (loop) {
      const bool corner = edges_on_side >= sideLength(heading);
      turn = corner ? -1 : 0;
      if (!onGrid(grid, node + kSteps[(heading + turn + 4) % 4]))
        throw std::invalid_argument("the loop leaves the road grid");
      edges_on_side = corner ? 1 : edges_on_side + 1;
    } else {
      std::vector<int> turns;
      for (int t : {0, 1, -1})
        if (onGrid(grid, node + kSteps[(heading + t + 4) % 4])) turns.push_back(t);
      const bool can_go_straight = std::find(turns.begin(), turns.end(), 0) != turns.end();
      if (!can_go_straight || (turns.size() > 1 && rng.chance(request.turn_rate))) {
        std::vector<int> options;
        for (int t : turns)
          if (t != 0) options.push_back(t);
        turn = options[rng.below(static_cast<int>(options.size()))];
      }
    }
    const int out = (heading + turn + 4) % 4;
    if (turn == 0) {
      path.straight(to_centre);
    } else {
      const Vector2d d_out = stepDirection(out);
      const double b_out = laneOffsetOn(roadAlong(grid, node, out), request.lane);
      const Vector2d corner = centre + a_in * rightOf(d_in) + b_out * rightOf(d_out);
      // Room before the corner (from the intersection's entry) and after it (to its exit).
      const double room_in = (corner - path.end()).dot(d_in) - (to_centre - crossingHalfWidth(node, heading));
      const double room_out = roadAlong(grid, node, heading).halfWidth() - a_in * rightOf(d_in).dot(d_out);
      const double tangent = std::min(room_in, room_out) + kTurnLead;
      path.straight((corner - path.end()).dot(d_in) - tangent);
      path.turn(tangent, turn);
    }
    heading = out;
    node += kSteps[heading];
  }
  return route;
}

}  // namespace lidarloc::sim
