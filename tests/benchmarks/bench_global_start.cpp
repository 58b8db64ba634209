// bench_global_start [TOWN] [STARTS]: the global start (`localize --init global`) from
// random places of a built-in town, with its traffic. Each start is the first scan of
// a drive of another seed (the ego at rest on a lane somewhere in the town); it is
// right when the pose is within 0.5 m and 2 degrees of the truth. Prints a Markdown
// table: success rate and time per start (place search + verification), beside the
// one-off cost of the survey map and the place index.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/common/error.h"
#include "pipeline/localization/global_search.h"
#include "pipeline/localization/localizer.h"
#include "pipeline/localization/map_building.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/simulation/simulation.h"

using namespace lidarloc;

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  const std::string town_name = argc > 1 ? argv[1] : "downtown";
  const int starts = argc > 2 ? std::atoi(argv[2]) : 100;
  const auto town = std::make_shared<const sim::Town>(sim::loadTown(town_name));

  auto t = Clock::now();
  const PriorMap map = surveyMap(*town, {});
  const double survey_s = secondsSince(t);
  t = Clock::now();
  const GlobalSearch search(map);
  const double index_s = secondsSince(t);

  const ParameterDefaults& defaults = ParameterDefaults::builtin();
  const LocalizationParams params = LocalizationParams::fromParameters(defaults.values(kLocalizeSection));
  const PlausibilityLimits limits = PlausibilityLimits::fromParameters(defaults.values("plausibility"));
  std::vector<double> seconds;
  int right = 0, refused = 0, places_found = 0;
  for (int seed = 1; seed <= starts; ++seed) {
    sim::SimulationConfig config;
    config.town = town_name;
    config.seed = static_cast<std::uint64_t>(seed) * 7919;
    config.frames = 1;
    const sim::Simulation drive(town, config);
    const PointCloud scan = drive.scan(0);
    const Pose truth = drive.sensorPose(drive.frameTimestamp(0));
    MapLocalizer localizer(map, params, defaults.values("lidarloc"), limits);
    t = Clock::now();
    std::vector<Pose> hypotheses;
    for (const GlobalSearch::Candidate& c : search.candidates(scan, kGlobalStartCandidates))
      hypotheses.push_back(c.pose);
    const double search_s = secondsSince(t);
    // The place search found the start when a candidate lies within 2 m and 10 degrees.
    const bool found = std::any_of(hypotheses.begin(), hypotheses.end(), [&](const Pose& h) {
      return (h.translation() - truth.translation()).head<2>().norm() <= 2.0 &&
             rotationAngle(h.linear().transpose() * truth.linear()) * 180.0 / M_PI <= 10.0;
    });
    places_found += found ? 1 : 0;
    bool ok = false;
    double error = -1;
    try {
      if (!hypotheses.empty()) {
        const LocalizedFrame f = localizer.start(scan, drive.frameTimestamp(0), hypotheses);
        error = (f.pose.translation() - truth.translation()).norm();
        const double angle = rotationAngle(f.pose.linear().transpose() * truth.linear()) * 180.0 / M_PI;
        ok = error <= 0.5 && angle <= 2.0;
      }
    } catch (const Error&) {
      ++refused;  // no candidate matched well enough: an honest "don't know"
    }
    seconds.push_back(secondsSince(t));
    right += ok ? 1 : 0;
    const char* verdict = ok ? "right" : error < 0 ? "refused" : "wrong";
    std::fprintf(stderr,
                 "start %d/%d: %s in %.2f s (place search %.2f s, %s among the candidates; inlier ratio %.2f, "
                 "runner-up %.2f)\n",
                 seed, starts, verdict, seconds.back(), search_s, found ? "truth" : "truth not",
                 localizer.startReport().inlier_ratio, localizer.startReport().runner_up_inlier_ratio);
  }
  std::printf("## Global start in %s (%d random starts, %zu places)\n\n", town_name.c_str(), starts, search.places());
  std::printf(
      "| right (<= 0.5 m, 2 deg) | refused | wrong | truth among the %zu candidates | median s | p95 s | max s | "
      "survey map s | place index s |\n",
      kGlobalStartCandidates);
  std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  std::printf("| %.1f %% | %d | %d | %.1f %% | %.2f | %.2f | %.2f | %.1f | %.1f |\n", 100.0 * right / starts, refused,
              starts - right - refused, 100.0 * places_found / starts, quantile(seconds, 0.5), quantile(seconds, 0.95),
              quantile(seconds, 1.0), survey_s, index_s);
  return 0;
}
