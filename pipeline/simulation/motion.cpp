#include "pipeline/simulation/motion.h"

#include <algorithm>
#include <cmath>

#include "pipeline/common/atomic_output.h"

namespace lidarloc::sim {
namespace {

constexpr double kStep = 0.02;           // s; 50 Hz integration
constexpr double kProfileSpacing = 0.5;  // m
constexpr double kMaxDeceleration = 8.0;
constexpr double kLookAhead = 60.0;  // m, how far a driver watches for vehicles in front
constexpr double kLaneHalfWidth = 1.8;
constexpr double kPredictionHorizons[] = {0.0, 0.8, 1.6};  // s

// Desired speed along the route: the speed limit, lowered where the curvature needs
// it, and lowered ahead of that so that the driver brakes comfortably in time.
std::vector<double> desiredSpeedProfile(const Driver& d) {
  const Path& path = d.route.path;
  const int n = static_cast<int>(std::ceil(path.length() / kProfileSpacing)) + 1;
  std::vector<double> v(n, d.speed_limit);
  for (int i = 0; i < n; ++i) {
    if (i % 4096 == 0) throwIfInterrupted();  // a route of hundreds of kilometres takes seconds
    double curvature = 0;
    for (double ds : {-1.0, 0.0, 1.0})
      curvature = std::max(curvature, std::abs(path.at(i * kProfileSpacing + ds).curvature));
    if (curvature > 1e-6) v[i] = std::min(v[i], std::sqrt(d.max_lateral_acceleration / curvature));
  }
  for (int i = n - 2; i >= 0; --i)
    v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2 * d.comfortable_deceleration * kProfileSpacing));
  return v;
}

double sampleProfile(const std::vector<double>& v, double s) {
  const double x = std::max(0.0, s / kProfileSpacing);
  const std::size_t i = std::min(static_cast<std::size_t>(x), v.size() - 1);
  if (i + 1 >= v.size()) return v.back();
  const double t = x - static_cast<double>(i);
  return (1 - t) * v[i] + t * v[i + 1];
}

struct AgentState {
  double s, v;
  std::size_t next_stop = 0;
  double stopped_for = 0;
  PathPoint point;
};

}  // namespace

Motion::Motion(double dt, std::vector<double> distance, std::vector<double> speed)
    : dt_(dt), distance_(std::move(distance)), speed_(std::move(speed)) {}

double Motion::distanceAt(double t) const {
  if (t <= 0) return distance_.front() + speed_.front() * t;
  const double x = t / dt_;
  const std::size_t i = static_cast<std::size_t>(x);
  if (i + 1 >= distance_.size()) return distance_.back() + speed_.back() * (t - duration());
  const double tau = t - static_cast<double>(i) * dt_;
  const double a = (speed_[i + 1] - speed_[i]) / dt_;
  return distance_[i] + speed_[i] * tau + 0.5 * a * tau * tau;
}

double Motion::speedAt(double t) const {
  if (t <= 0) return speed_.front();
  const double x = t / dt_;
  const std::size_t i = static_cast<std::size_t>(x);
  if (i + 1 >= speed_.size()) return speed_.back();
  const double f = x - static_cast<double>(i);
  return (1 - f) * speed_[i] + f * speed_[i + 1];
}

DrivingResult simulateDriving(const std::vector<Driver>& drivers, double duration, bool until_ego_finishes) {
  const std::size_t n = drivers.size();
  std::vector<std::vector<double>> profiles;
  std::vector<AgentState> state(n);
  std::vector<std::vector<double>> distance(n), speed(n);
  for (std::size_t i = 0; i < n; ++i) {
    profiles.push_back(desiredSpeedProfile(drivers[i]));
    state[i].s = drivers[i].start_s;
    state[i].v = drivers[i].start_speed;
    while (state[i].next_stop < drivers[i].route.stops.size() &&
           drivers[i].route.stops[state[i].next_stop].s < state[i].s)
      ++state[i].next_stop;
  }
  DrivingResult result;
  const auto steps = static_cast<std::size_t>(std::ceil(duration / kStep));
  std::vector<double> accel(n);
  for (std::size_t step = 0;; ++step) {
    if (step % 1024 == 0) throwIfInterrupted();  // planned before the first frame
    for (std::size_t i = 0; i < n; ++i) {
      state[i].point = drivers[i].route.path.at(state[i].s);
      distance[i].push_back(state[i].s);
      speed[i].push_back(state[i].v);
    }
    const Driver& ego = drivers.front();
    if (until_ego_finishes && result.ego_finished_at < 0 && state[0].v < 1e-3 &&
        state[0].s > ego.route.path.length() - ego.min_gap - 0.5)
      result.ego_finished_at = static_cast<double>(step) * kStep;
    if (step >= steps || result.ego_finished_at >= 0) break;

    // Who is in front of whom, within the lane: now, or soon (a car about to cross
    // the lane ahead at an intersection). `now` tells which.
    std::vector<Eigen::Vector2d> forward(n);
    for (std::size_t i = 0; i < n; ++i)
      forward[i] = {std::cos(state[i].point.heading), std::sin(state[i].point.heading)};
    auto ahead = [&](std::size_t i, std::size_t j, double& along, bool& now) {
      for (double horizon : kPredictionHorizons) {
        const Eigen::Vector2d rel =
            state[j].point.position + forward[j] * (state[j].v * horizon) - state[i].point.position;
        along = rel.dot(forward[i]);
        const double lateral = std::abs(rel.x() * forward[i].y() - rel.y() * forward[i].x());
        now = horizon == 0;
        if (along > 0 && along < kLookAhead && lateral < kLaneHalfWidth) return true;
      }
      return false;
    };
    for (std::size_t i = 0; i < n; ++i) {
      const Driver& d = drivers[i];
      AgentState& a = state[i];
      const double v0 = std::max(0.5, sampleProfile(profiles[i], a.s));
      const double brake_term = 2 * std::sqrt(d.max_acceleration * d.comfortable_deceleration);
      double interaction = 0;  // IDM's (s*/gap)^2, for the most demanding obstacle
      auto obstacle = [&](double gap, double closing_speed) {
        const double desired = d.min_gap + std::max(0.0, a.v * d.time_headway + a.v * closing_speed / brake_term);
        interaction = std::max(interaction, std::pow(desired / std::max(gap, 0.1), 2));
      };
      for (std::size_t j = 0; j < n; ++j) {
        double along = 0, back = 0;
        bool now = false, back_now = false;
        if (j == i || !ahead(i, j, along, now)) continue;
        if (j > i && ahead(j, i, back, back_now)) continue;  // mutual: the lower index goes first
        // A car in front moves on with its speed; one about to cross is in the way as it stands.
        const double leader_speed = now ? state[j].v * forward[j].dot(forward[i]) : 0.0;
        obstacle(along - 0.5 * (d.length + drivers[j].length), a.v - leader_speed);
      }
      // A stop (or the route's end) is a standing obstacle min_gap beyond where the centre halts.
      if (a.next_stop < d.route.stops.size()) obstacle(d.route.stops[a.next_stop].s - a.s + d.min_gap, a.v);
      obstacle(d.route.path.length() - a.s + d.min_gap, a.v);
      const double free_term = 1 - std::pow(a.v / v0, 4);
      accel[i] = std::clamp(d.max_acceleration * (free_term - interaction), -kMaxDeceleration, d.max_acceleration);
    }
    for (std::size_t i = 0; i < n; ++i) {
      AgentState& a = state[i];
      const double v_next = std::max(0.0, a.v + accel[i] * kStep);
      a.s += 0.5 * (a.v + v_next) * kStep;
      a.v = v_next;
      // Waiting at a stop: once halted close to it for long enough, drive on.
      const auto& stops = drivers[i].route.stops;
      if (a.next_stop < stops.size()) {
        const Stop& stop = stops[a.next_stop];
        if (a.v < 0.05 && std::abs(stop.s - a.s) < 1.5) a.stopped_for += kStep;
        if (a.stopped_for >= stop.seconds || a.s > stop.s + 1.0) {
          ++a.next_stop;
          a.stopped_for = 0;
        }
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) result.motions.emplace_back(kStep, std::move(distance[i]), std::move(speed[i]));
  return result;
}

}  // namespace lidarloc::sim
