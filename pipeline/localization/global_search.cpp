#include "pipeline/localization/global_search.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <utility>

#include "pipeline/common/error.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

constexpr float kCell = 1.0f;           // [m] grid cell
constexpr int kSectors = 120;           // 3 degrees each
constexpr float kProfileRange = 40.0f;  // [m], a whole number of cells (profiles hold bytes)
// [m] above the ground: the band just above a roof LIDAR (above most cars), where
// every preset sees a wall from a few metres on (the HDL-64's +2 degrees reach 2.4 m
// at about 14 m; higher bands are seen only far away, so near structure differs).
constexpr float kBandLow = 1.9f;
constexpr float kBandHigh = 2.4f;
constexpr int kHistogramBins = 8;
constexpr float kMismatchCap = 10.0f;     // [m] per sector: traffic may hide a wall
constexpr std::size_t kShortlist = 8000;  // places compared under every shift
// The scan's ground: this quantile of the heights of its points within this ring.
constexpr double kGroundQuantile = 0.1;
constexpr float kGroundRingMin = 3.0f, kGroundRingMax = 15.0f;
// The LIDAR's top beam: this quantile of the elevations of the scan's points, and the
// points within this angle below it [rad] (a third of the HDL-64's spacing up there).
constexpr double kTopBeamQuantile = 0.999;
constexpr float kTopBeamWidth = 0.1f * static_cast<float>(M_PI) / 180.0f;

constexpr double kTwoPi = 2.0 * M_PI;

int sectorOf(float x, float y) {
  double a = std::atan2(y, x);
  if (a < 0) a += kTwoPi;
  return std::min(kSectors - 1, static_cast<int>(a / kTwoPi * kSectors));
}

// The share of sectors per range bin. The nearest bin is left out: there the query has
// its unknown sectors, whose places mostly hold near structure.
template <class Range>
void histogramOf(const Range* profile, float* h) {
  std::fill(h, h + kHistogramBins, 0.0f);
  for (int s = 0; s < kSectors; ++s) {
    const int bin =
        std::min(kHistogramBins - 1, static_cast<int>(static_cast<float>(profile[s]) / kProfileRange * kHistogramBins));
    if (bin > 0) h[bin] += 1.0f / kSectors;
  }
}

float histogramDistance(const float* a, const float* b) {
  float d = 0;
  for (int i = 0; i < kHistogramBins; ++i) d += std::abs(a[i] - b[i]);
  return d;
}

// The mean mismatch over the query's `known` sectors (those > 0), with the place turned
// by the best shift, and that shift.
std::pair<float, int> bestShift(const std::vector<float>& query, float known, const std::uint8_t* place) {
  float best = std::numeric_limits<float>::infinity();
  int best_shift = 0;
  for (int shift = 0; shift < kSectors; ++shift) {
    float sum = 0;
    for (int i = 0; i < kSectors && sum < best * known; ++i)
      if (query[i] > 0)
        sum += std::min(kMismatchCap, std::abs(query[i] - static_cast<float>(place[(i + shift) % kSectors])));
    const float mean = sum / known;
    if (mean < best) best = mean, best_shift = shift;
  }
  return {best, best_shift};
}

// The grid spans the map's dense part: tiles of kTile metres that hold at least
// kMinTilePoints points. A stray point kilometres away (a bad return, a wrong pose)
// would otherwise size the grid; such points are left out of the search.
constexpr float kTile = 32.0f;
constexpr std::size_t kMinTilePoints = 16;
// 8 x 8 km at 1 m cells, about 320 MB of grid: a larger dense map is refused.
constexpr std::size_t kMaxCells = std::size_t{64} << 20;

Eigen::AlignedBox2f denseBounds(const PointCloud& cloud) {
  auto tileOf = [](const Eigen::Vector3f& p) {
    const auto tx = static_cast<std::int64_t>(std::floor(p.x() / kTile)),
               ty = static_cast<std::int64_t>(std::floor(p.y() / kTile));
    return std::make_pair(tx, ty);
  };
  std::map<std::pair<std::int64_t, std::int64_t>, std::size_t> points_per_tile;
  for (const Eigen::Vector3f& p : cloud.points) ++points_per_tile[tileOf(p)];
  Eigen::AlignedBox2f box;
  for (const Eigen::Vector3f& p : cloud.points)
    if (points_per_tile[tileOf(p)] >= kMinTilePoints) box.extend(p.head<2>());
  return box;
}

}  // namespace

GlobalSearch::GlobalSearch(const PriorMap& map) {
  const Eigen::AlignedBox2f box = denseBounds(map.cloud);
  if (box.isEmpty()) return;
  const double cells = (std::ceil(box.sizes().x() / kCell) + 1.0) * (std::ceil(box.sizes().y() / kCell) + 1.0);
  if (cells > static_cast<double>(kMaxCells)) {
    char message[200];
    std::snprintf(message, sizeof message,
                  "its dense part spans %.0f x %.0f m, more than the global start search covers (%zu km^2): give "
                  "--init X,Y,Z,YAW_DEG near the start, or a map of the area",
                  box.sizes().x(), box.sizes().y(), kMaxCells / 1000000);
    throw InputError(map.folder.empty() ? fs::path("the map") : map.folder, message);
  }
  origin_x_ = box.min().x();
  origin_y_ = box.min().y();
  width_ = static_cast<int>(std::ceil(box.sizes().x() / kCell)) + 1;
  height_ = static_cast<int>(std::ceil(box.sizes().y() / kCell)) + 1;
  ground_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_),
                 std::numeric_limits<float>::infinity());
  structure_.assign(ground_.size(), 0);
  const Eigen::AlignedBox2f grid(box.min(), box.min() + Eigen::Vector2f(width_, height_) * kCell);
  auto inGrid = [&](const Eigen::Vector3f& p) { return grid.contains(p.head<2>()); };
  auto cellOf = [&](const Eigen::Vector3f& p) {
    const int cx = std::clamp(static_cast<int>((p.x() - origin_x_) / kCell), 0, width_ - 1);
    const int cy = std::clamp(static_cast<int>((p.y() - origin_y_) / kCell), 0, height_ - 1);
    return static_cast<std::size_t>(cy) * width_ + cx;
  };
  for (const Eigen::Vector3f& p : map.cloud.points)
    if (inGrid(p)) ground_[cellOf(p)] = std::min(ground_[cellOf(p)], p.z());
  // A cell's ground is the lowest ground around it: a wall's cell may hold no road.
  std::vector<float> local = ground_;
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      float low = ground_[static_cast<std::size_t>(y) * width_ + x];
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx >= 0 && ny >= 0 && nx < width_ && ny < height_)
            low = std::min(low, ground_[static_cast<std::size_t>(ny) * width_ + nx]);
        }
      local[static_cast<std::size_t>(y) * width_ + x] = low;
    }
  for (const Eigen::Vector3f& p : map.cloud.points) {
    if (!inGrid(p)) continue;
    const std::size_t c = cellOf(p);
    const float above = p.z() - local[c];
    if (above >= kBandLow && above <= kBandHigh) structure_[c] = 1;
  }

  auto free = [&](int x, int y) {
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) return false;
        if (structure_[static_cast<std::size_t>(ny) * width_ + nx]) return false;
      }
    const float g = ground_[static_cast<std::size_t>(y) * width_ + x];
    // On the ground, not on a roof: as low as the ground around it.
    return std::isfinite(g) && g <= local[static_cast<std::size_t>(y) * width_ + x] + 0.5f;
  };
  for (int y = 1; y < height_ - 1; ++y)
    for (int x = 1; x < width_ - 1; ++x)
      if (free(x, y))
        places_.push_back({origin_x_ + (x + 0.5f) * kCell, origin_y_ + (y + 0.5f) * kCell,
                           ground_[static_cast<std::size_t>(y) * width_ + x]});
  profiles_.resize(places_.size() * kSectors);
  histograms_.resize(places_.size() * kHistogramBins);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, places_.size(), 256), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      profileAt(places_[i].x, places_[i].y, &profiles_[i * kSectors]);
      histogramOf(&profiles_[i * kSectors], &histograms_[i * kHistogramBins]);
    }
  });
}

void GlobalSearch::profileAt(float x, float y, std::uint8_t* profile) const {
  for (int s = 0; s < kSectors; ++s) {
    profile[s] = static_cast<std::uint8_t>(kProfileRange);
    const double angle = (s + 0.5) * kTwoPi / kSectors;
    const auto dx = static_cast<float>(std::cos(angle)), dy = static_cast<float>(std::sin(angle));
    for (float r = kCell; r < kProfileRange; r += kCell) {
      const int cx = static_cast<int>((x + r * dx - origin_x_) / kCell);
      const int cy = static_cast<int>((y + r * dy - origin_y_) / kCell);
      if (cx < 0 || cy < 0 || cx >= width_ || cy >= height_) break;
      if (structure_[static_cast<std::size_t>(cy) * width_ + cx]) {
        profile[s] = static_cast<std::uint8_t>(r);
        break;
      }
    }
  }
}

std::vector<GlobalSearch::Candidate> GlobalSearch::candidates(const PointCloud& scan, std::size_t count) const {
  // The scan's ground below the sensor, from the points around the car.
  std::vector<float> heights;
  for (const Eigen::Vector3f& p : scan.points) {
    const float r = p.head<2>().norm();
    if (r >= kGroundRingMin && r <= kGroundRingMax) heights.push_back(p.z());
  }
  if (heights.size() < 100 || places_.empty()) return {};
  const auto quantile = static_cast<std::size_t>(kGroundQuantile * static_cast<double>(heights.size()));
  std::nth_element(heights.begin(), heights.begin() + static_cast<std::ptrdiff_t>(quantile), heights.end());
  const float ground = heights[quantile];

  // Near the car the band lies above the LIDAR's top beam (the HDL-64's +2 degrees reach
  // it from 4 m out only), so structure there is unseen. A sector whose top beam ends on
  // something within that range, with no point in the band, tells nothing: unknown (-1).
  std::vector<float> elevations;
  for (const Eigen::Vector3f& p : scan.points) {
    const float r = p.head<2>().norm();
    if (r >= kGroundRingMin) elevations.push_back(std::atan2(p.z(), r));
  }
  const auto top = static_cast<std::size_t>(kTopBeamQuantile * static_cast<double>(elevations.size()));
  std::nth_element(elevations.begin(), elevations.begin() + static_cast<std::ptrdiff_t>(top), elevations.end());
  const float top_elevation = elevations[top];
  const float band_above_sensor = kBandLow + ground;
  const float band_unseen_within = band_above_sensor <= 0 ? 0
                                   : top_elevation > 0    ? band_above_sensor / std::tan(top_elevation)
                                                          : kProfileRange;
  const float top_beam_slope = std::tan(top_elevation - kTopBeamWidth);
  std::vector<float> query(kSectors, kProfileRange);
  std::vector<float> top_beam_end(kSectors, 0.0f);  // 0 where the top beam hit nothing
  bool any = false;
  for (const Eigen::Vector3f& p : scan.points) {
    const float above = p.z() - ground;
    const float r = p.head<2>().norm();
    const bool in_band = above >= kBandLow && above <= kBandHigh && r < kProfileRange;
    const bool on_top_beam = p.z() >= r * top_beam_slope;
    if (r < kCell || !(in_band || on_top_beam)) continue;
    const int sector = sectorOf(p.x(), p.y());
    if (on_top_beam) top_beam_end[sector] = std::max(top_beam_end[sector], r);
    if (in_band) {
      query[sector] = std::min(query[sector], r);
      any = true;
    }
  }
  if (!any) return {};
  for (int s = 0; s < kSectors; ++s)
    if (query[s] == kProfileRange && top_beam_end[s] > 0 && top_beam_end[s] < band_unseen_within) query[s] = -1;
  const auto known = static_cast<float>(std::count_if(query.begin(), query.end(), [](float r) { return r > 0; }));
  float histogram[kHistogramBins];
  histogramOf(query.data(), histogram);

  std::vector<std::pair<float, std::size_t>> ranked(places_.size());
  for (std::size_t i = 0; i < places_.size(); ++i)
    ranked[i] = {histogramDistance(histogram, &histograms_[i * kHistogramBins]), i};
  const std::size_t shortlist = std::min(kShortlist, ranked.size());
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(shortlist), ranked.end());

  std::vector<std::pair<std::pair<float, int>, std::size_t>> matched(shortlist);
  tbb::parallel_for(std::size_t{0}, shortlist, [&](std::size_t k) {
    matched[k] = {bestShift(query, known, &profiles_[ranked[k].second * kSectors]), ranked[k].second};
  });
  std::sort(matched.begin(), matched.end(), [](const auto& a, const auto& b) { return a.first.first < b.first.first; });

  std::vector<Candidate> out;
  for (std::size_t k = 0; k < std::min(count, matched.size()); ++k) {
    const Place& place = places_[matched[k].second];
    const double yaw = (matched[k].first.second + 0.0) * kTwoPi / kSectors;
    Candidate c;
    c.pose = Pose::Identity();
    c.pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    c.pose.translation() = Eigen::Vector3d(place.x, place.y, place.ground - ground);
    c.distance = matched[k].first.first;
    out.push_back(c);
  }
  return out;
}

}  // namespace lidarloc
