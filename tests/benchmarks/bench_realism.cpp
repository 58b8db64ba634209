// How much simulated scans behave like real ones: the same statistics of simulated
// hdl64 scans of each town beside the shared real KITTI HDL-64E sweeps, and (for
// information: MulRan's keyframes are preprocessed and cropped at 5 m) os1-64-gen1
// beside the shared MulRan keyframes. Prints one table and the targets it meets.
//
//   bench_realism [--ideal] [--figure PNG]
//     --ideal   the ideal world, for comparison
//     --figure  also draw the middle real scan beside simulated suburb frame 20, the
//               same view and the same intensity colouring (assets/readme/real-and-simulated.png)
//
// Scans: simulated frames 10, 15, 20, 25, 29 of seed 1 (for information, also those of
// suburb seeds 2 and 3, drives that start elsewhere in the town); real scans
// int(linspace(0, N - 1, 5)) of the folder. Statistics, pooled over the five scans of a
// column, all in the sensor frame (r = 3D range):
// - neighbourhoods: 5000 query points a scan drawn at random (fixed seed) among the
//   points with 5 <= r <= 30 m; each query's 20 nearest neighbours in the whole scan,
//   itself included; population covariance, eigenvalues l1 >= l2 >= l3 (clipped at 0).
//   planar: (l2 - l3) / l1 > 0.7; scattering (vegetation-like): l3 / l1 > 0.1.
// - plane RMS: median of sqrt(l3) over the planar neighbourhoods; wall RMS: the same
//   over planar neighbourhoods whose normal (l3's eigenvector) is within 17 degrees of
//   horizontal (|n_z| < sin 17 degrees).
// - ground: points with 5 <= r <= 20 m within 0.5 m of the ground plane below the
//   sensor (its mount height), in 2 x 2 m cells of at least 20 points; a least-squares
//   plane z = ax + by + c per cell; the cell's RMS of vertical residuals; the median
//   over cells. "Within rings": the same after removing, in each cell, the mean
//   residual of each 0.1 degree elevation ring (floor(elevation / 0.1)).
// - share of all points above -8.5 degrees elevation; points per scan; intensity
//   median and share >= 0.5, over all points (MulRan's raw intensity is scaled by its
//   largest value).
// Targets (issue 27): suburb planar and scattering shares within 25 % of KITTI's; in
// both towns plane and wall RMS within 20 %, ground within rings within 30 %, the share
// above -8.5 degrees within 5 points, points per scan within 10 %, intensity median
// within 30 %.
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/recording/scan_io.h"
#include "pipeline/simulation/random.h"
#include "pipeline/simulation/simulation.h"
#include "viz/figure.h"
#include "viz/image.h"
#include "viz/offscreen.h"

using namespace lidarloc;
namespace fs = std::filesystem;

namespace {

constexpr int kScans = 5;
constexpr int kQueriesPerScan = 5000;
constexpr int kNeighbours = 20;
constexpr double kPlanar = 0.7, kScattering = 0.1;
const double kWallNormalZ = std::sin(17.0 * M_PI / 180.0);

struct Scan {
  PointCloud cloud;
  double sensor_height;
};

struct Statistics {
  double planar_share = 0, scattering_share = 0, plane_rms = 0, wall_rms = 0, ground_rms = 0, ground_ring_rms = 0;
  double above_share = 0, points_per_scan = 0, intensity_median = 0, intensity_bright_share = 0;
};

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

// Residual RMS of each 2 x 2 m ground cell: as they are, and with each elevation
// ring's mean removed.
void groundCells(const Scan& scan, std::vector<double>& rms, std::vector<double>& ring_rms) {
  std::map<std::pair<long, long>, std::vector<Eigen::Vector3d>> cells;
  for (const Eigen::Vector3f& pf : scan.cloud.points) {
    const Eigen::Vector3d p = pf.cast<double>();
    const double r = p.norm();
    if (r < 5 || r > 20 || std::abs(p.z() + scan.sensor_height) >= 0.5) continue;
    cells[{static_cast<long>(std::floor(p.x() / 2)), static_cast<long>(std::floor(p.y() / 2))}].push_back(p);
  }
  for (const auto& [cell, points] : cells) {
    if (points.size() < 20) continue;
    Eigen::MatrixXd a(points.size(), 3);
    Eigen::VectorXd z(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      a.row(i) << points[i].x(), points[i].y(), 1.0;
      z(i) = points[i].z();
    }
    const Eigen::Vector3d plane = a.colPivHouseholderQr().solve(z);
    const Eigen::VectorXd residual = z - a * plane;
    rms.push_back(std::sqrt(residual.squaredNorm() / residual.size()));
    std::map<long, std::pair<double, int>> rings;
    std::vector<long> ring_of(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double elevation = std::atan2(points[i].z(), points[i].head<2>().norm()) * 180 / M_PI;
      ring_of[i] = static_cast<long>(std::floor(elevation / 0.1));
      rings[ring_of[i]].first += residual(i);
      rings[ring_of[i]].second += 1;
    }
    double sum = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const auto& [total, count] = rings[ring_of[i]];
      const double e = residual(i) - total / count;
      sum += e * e;
    }
    ring_rms.push_back(std::sqrt(sum / static_cast<double>(points.size())));
  }
}

Statistics statisticsOf(const std::vector<Scan>& scans, double intensity_scale) {
  Statistics s;
  std::size_t queries = 0, planar = 0, scattering = 0, points = 0, above = 0;
  std::vector<double> plane_rms, wall_rms, ground_rms, ground_ring_rms, intensity;
  const double above_sin = std::sin(-8.5 * M_PI / 180);
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const PointCloud& cloud = scans[k].cloud;
    pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_cloud(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<std::size_t> candidates;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      pcl_cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      const double r = p.norm();
      if (r >= 5 && r <= 30) candidates.push_back(i);
      if (r > 0 && p.z() / r > above_sin) ++above;
      intensity.push_back(cloud.intensity.empty() ? 0.0 : cloud.intensity[i] * intensity_scale);
    }
    points += cloud.size();
    // A partial Fisher-Yates shuffle with lidarloc's portable generator.
    sim::Rng rng(7, k);
    const std::size_t n = std::min<std::size_t>(kQueriesPerScan, candidates.size());
    for (std::size_t i = 0; i < n; ++i)
      std::swap(candidates[i], candidates[i + static_cast<std::size_t>(rng.uniform() * (candidates.size() - i))]);
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(pcl_cloud);
    std::vector<int> index(kNeighbours);
    std::vector<float> distance(kNeighbours);
    for (std::size_t q = 0; q < n; ++q) {
      if (tree.nearestKSearch((*pcl_cloud)[candidates[q]], kNeighbours, index, distance) < kNeighbours) continue;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int i : index) mean += cloud.points[i].cast<double>();
      mean /= kNeighbours;
      Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
      for (int i : index) {
        const Eigen::Vector3d d = cloud.points[i].cast<double>() - mean;
        covariance += d * d.transpose();
      }
      covariance /= kNeighbours;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
      const double l3 = std::max(0.0, eigen.eigenvalues()(0)), l2 = std::max(0.0, eigen.eigenvalues()(1)),
                   l1 = std::max(0.0, eigen.eigenvalues()(2));
      ++queries;
      if (!(l1 > 0)) continue;
      if ((l2 - l3) / l1 > kPlanar) {
        ++planar;
        plane_rms.push_back(std::sqrt(l3));
        if (std::abs(eigen.eigenvectors().col(0).z()) < kWallNormalZ) wall_rms.push_back(std::sqrt(l3));
      }
      if (l3 / l1 > kScattering) ++scattering;
    }
    groundCells(scans[k], ground_rms, ground_ring_rms);
  }
  s.planar_share = 100.0 * planar / queries;
  s.scattering_share = 100.0 * scattering / queries;
  s.plane_rms = 100 * median(plane_rms);
  s.wall_rms = 100 * median(wall_rms);
  s.ground_rms = 100 * median(ground_rms);
  s.ground_ring_rms = 100 * median(ground_ring_rms);
  s.above_share = 100.0 * above / points;
  s.points_per_scan = static_cast<double>(points) / scans.size();
  s.intensity_median = median(intensity);
  s.intensity_bright_share =
      100.0 * std::count_if(intensity.begin(), intensity.end(), [](double i) { return i >= 0.5; }) / intensity.size();
  return s;
}

std::vector<Scan> simulatedScans(const std::string& town, const std::string& preset, bool ideal,
                                 std::initializer_list<unsigned> seeds = {1}) {
  const auto layout = std::make_shared<const sim::Town>(sim::loadTown(town, std::nullopt, ideal));
  std::vector<Scan> scans;
  for (unsigned seed : seeds) {
    sim::SimulationConfig config;
    config.town = town;
    config.seed = seed;
    config.lidar = sim::lidarPreset(preset);
    config.frames = 30;
    config.ideal = ideal;
    const sim::Simulation simulation(layout, config);
    for (std::size_t frame : {10, 15, 20, 25, 29}) {
      std::fprintf(stderr, "\rsimulating %s (%s) seed %u frame %zu ", town.c_str(), preset.c_str(), seed, frame);
      scans.push_back({simulation.scan(frame), config.lidar.mount.z});
    }
  }
  std::fprintf(stderr, "\n");
  return scans;
}

// Five scans spread over a folder of real ones; empty when the shared data is absent.
std::vector<Scan> realScans(const fs::path& folder, double sensor_height) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.is_regular_file() && entry.path().extension() != ".md") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  std::vector<Scan> scans;
  if (files.size() < kScans) return scans;
  for (int k = 0; k < kScans; ++k) {
    const auto i = static_cast<std::size_t>(static_cast<double>(k) * (files.size() - 1) / (kScans - 1));
    PointCloud cloud = readScan(files[i]);
    PointCloud kept;
    for (std::size_t p = 0; p < cloud.size(); ++p)
      if (cloud.points[p].allFinite()) {
        kept.points.push_back(cloud.points[p]);
        kept.intensity.push_back(cloud.intensity.empty() ? 0.0f : cloud.intensity[p]);
      }
    scans.push_back({std::move(kept), sensor_height});
  }
  return scans;
}

double largestIntensity(const std::vector<Scan>& scans) {
  float largest = 0;
  for (const Scan& s : scans)
    for (float i : s.cloud.intensity) largest = std::max(largest, i);
  return largest > 0 ? largest : 1;
}

// One scan, within 30 m, as seen from behind and above on the left.
viz::ScenePanel scanPanel(const std::string& title, const PointCloud& cloud) {
  viz::ScenePanel panel;
  panel.title = title;
  viz::CloudLayer layer;
  layer.coloring = viz::CloudColoring::Intensity;
  layer.point_size = 1.5f;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.points[i].head<2>().norm() < 30) {
      layer.points.push_back(cloud.points[i]);
      layer.intensity.push_back(std::min(cloud.intensity[i], 1.0f));
    }
  panel.clouds.push_back(std::move(layer));
  panel.camera.kind = viz::Camera::Kind::Perspective;
  panel.camera.azimuth_deg = -130;
  panel.camera.elevation_deg = 30;
  panel.camera.bounds = std::pair(Eigen::Vector3d(-30, -30, -2.5), Eigen::Vector3d(30, 30, 8));
  panel.color_scale = viz::ColorScale{"intensity", std::pair(0.0, 0.6), viz::ColorMap::Viridis};
  return panel;
}

void writeFigure(const fs::path& path, const PointCloud& real, const PointCloud& simulated) {
  viz::Figure figure;
  figure.title = "A real scan beside a simulated one";
  figure.subtitle = "KITTI raw drive (HDL-64E) and lidarloc's suburb (hdl64 preset), points within 30 m";
  figure.columns = 2;
  figure.panels.push_back(scanPanel("real: KITTI raw drive, scan 10", real));
  figure.panels.push_back(scanPanel("simulated: suburb, seed 1, frame 20", simulated));
  viz::OffscreenRenderer renderer;
  checkOutputFile(path, {"bench_realism", {}, false}, viz::isLidarlocPng);
  renderer.writePng(figure, path, {1600, 700});
  std::fprintf(stderr, "wrote %s\n", path.c_str());
}

struct Row {
  const char* name;
  const char* unit;
  std::function<double(const Statistics&)> value;
  double relative_tolerance;  // share of the real value; 0: none
  double absolute_tolerance;  // in the unit; 0: none
  bool suburb_only;
};

}  // namespace

int main(int argc, char** argv) {
  bool ideal = false;
  fs::path figure;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--ideal") == 0) {
      ideal = true;
    } else if (std::strcmp(argv[i], "--figure") == 0 && i + 1 < argc) {
      figure = argv[++i];
    } else {
      std::fprintf(stderr, "usage: bench_realism [--ideal] [--figure PNG]\n");
      return 2;
    }
  }
  const fs::path shared = LIDARLOC_SHARED_DATA_DIR;
  const std::vector<Scan> kitti = realScans(shared / "kitti-raw-drive" / "scans", 1.73);
  if (kitti.empty()) {
    std::printf("bench_realism: the shared KITTI sweeps (%s) are absent; nothing to compare with\n",
                (shared / "kitti-raw-drive").c_str());
    return 0;
  }
  const Statistics real = statisticsOf(kitti, 1.0);
  const Statistics downtown = statisticsOf(simulatedScans("downtown", "hdl64", ideal), 1.0);
  const std::vector<Scan> suburb_scans = simulatedScans("suburb", "hdl64", ideal);
  const Statistics suburb = statisticsOf(suburb_scans, 1.0);
  const Statistics suburb_elsewhere = statisticsOf(simulatedScans("suburb", "hdl64", ideal, {2, 3}), 1.0);
  if (!figure.empty()) writeFigure(figure, kitti[2].cloud, suburb_scans[2].cloud);
  const std::vector<Scan> mulran_scans = realScans(shared / "mulran-kaist03" / "scans", 1.43);
  const bool have_mulran = !mulran_scans.empty();
  const Statistics mulran = have_mulran ? statisticsOf(mulran_scans, 1.0 / largestIntensity(mulran_scans)) : real;
  const Statistics os1 = statisticsOf(simulatedScans("suburb", "os1-64-gen1", ideal), 1.0);

  const std::vector<Row> rows = {
      {"planar neighbourhoods (l2-l3)/l1 > 0.7", "%", [](const Statistics& s) { return s.planar_share; }, 0.25, 0,
       true},
      {"scattering neighbourhoods l3/l1 > 0.1", "%", [](const Statistics& s) { return s.scattering_share; }, 0.25, 0,
       true},
      {"plane RMS of planar neighbourhoods, median", "cm", [](const Statistics& s) { return s.plane_rms; }, 0.20, 0,
       false},
      {"wall planes (normal within 17 deg of horizontal), RMS", "cm", [](const Statistics& s) { return s.wall_rms; },
       0.20, 0, false},
      {"ground 5-20 m, 2x2 m cells, RMS to a local plane", "cm", [](const Statistics& s) { return s.ground_rms; }, 0, 0,
       false},
      {"the same within 0.1 deg elevation rings", "cm", [](const Statistics& s) { return s.ground_ring_rms; }, 0.30, 0,
       false},
      {"points above -8.5 deg elevation", "%", [](const Statistics& s) { return s.above_share; }, 0, 5, false},
      {"points per scan", "", [](const Statistics& s) { return s.points_per_scan; }, 0.10, 0, false},
      {"intensity median (0..1)", "", [](const Statistics& s) { return s.intensity_median; }, 0.30, 0, false},
      {"intensity share >= 0.5", "%", [](const Statistics& s) { return s.intensity_bright_share; }, 0, 0, false},
  };
  std::printf("Realism of simulated scans%s (hdl64 beside KITTI; os1-64-gen1 beside MulRan, for information)\n\n",
              ideal ? " in the ideal world" : "");
  std::printf(
      "| statistic | sim downtown | sim suburb | real KITTI | target | sim suburb, seeds 2 and 3 | sim os1-64-gen1 "
      "suburb | real MulRan |\n");
  std::printf("|---|---:|---:|---:|---|---:|---:|---:|\n");
  int met = 0, missed = 0;
  for (const Row& row : rows) {
    const double r = row.value(real);
    auto holds = [&](double v) {
      if (row.relative_tolerance > 0) return std::abs(v - r) <= row.relative_tolerance * std::abs(r);
      return std::abs(v - r) <= row.absolute_tolerance;
    };
    std::string target = "-";
    const bool has_target = row.relative_tolerance > 0 || row.absolute_tolerance > 0;
    if (has_target) {
      char text[96];
      if (row.relative_tolerance > 0)
        std::snprintf(text, sizeof text, "within %.0f %%", 100 * row.relative_tolerance);
      else
        std::snprintf(text, sizeof text, "within %.0f points", row.absolute_tolerance);
      target = text;
      const bool town_ok = holds(row.value(suburb)) && (row.suburb_only || holds(row.value(downtown)));
      target += row.suburb_only ? " (suburb): " : ": ";
      target += town_ok ? "met" : "MISSED";
      (town_ok ? met : missed) += 1;
    }
    const char* format = row.value(real) > 1000 ? "%.0f" : "%.2f";
    auto cell = [&](double v) {
      char text[32];
      std::snprintf(text, sizeof text, format, v);
      return std::string(text);
    };
    std::printf("| %s%s%s%s | %s | %s | %s | %s | %s | %s | %s |\n", row.name, *row.unit ? " (" : "", row.unit,
                *row.unit ? ")" : "", cell(row.value(downtown)).c_str(), cell(row.value(suburb)).c_str(),
                cell(r).c_str(), target.c_str(), cell(row.value(suburb_elsewhere)).c_str(),
                cell(row.value(os1)).c_str(), have_mulran ? cell(row.value(mulran)).c_str() : "absent");
  }
  std::printf("\ntargets met: %d of %d\n", met, met + missed);
  return 0;
}
