// Reading one 120k-point scan (an HDL-64 sweep's size: x y z intensity time) in every
// format lidarloc reads, from a warm page cache: bytes/s is the file's size over the
// time readScan takes (validation, parsing and the dropped-NaN check included), and
// points/s the same for points. The files are written once, by lidarloc's PLY writer
// and PCL's PCD writers.
#include <benchmark/benchmark.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "pipeline/common/allocation.h"
#include "pipeline/recording/scan_io.h"

namespace {

using namespace lidarloc;
namespace fs = std::filesystem;

constexpr std::size_t kPoints = 120000;

PointCloud sweep() {
  PointCloud cloud;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> range(2.f, 80.f), angle(-3.14159f, 3.14159f), up(-0.43f, 0.035f);
  for (std::size_t i = 0; i < kPoints; ++i) {
    const float r = range(rng), a = angle(rng), e = up(rng);
    cloud.points.emplace_back(r * std::cos(e) * std::cos(a), r * std::cos(e) * std::sin(a), r * std::sin(e));
    cloud.intensity.push_back(std::exp(-0.004f * r));
    cloud.time.push_back(-0.1f + 0.1f * static_cast<float>(i) / kPoints);
  }
  return cloud;
}

// The scan in `format`, written once per process.
fs::path scanFile(const std::string& format) {
  const fs::path dir = fs::temp_directory_path() / "lidarloc-bench-readers";
  fs::create_directories(dir);
  static const PointCloud cloud = sweep();
  if (format == "ply-ascii" || format == "ply-binary") {
    const fs::path file = dir / (format + ".ply");
    if (!fs::exists(file))
      writePly(file, cloud, format == "ply-ascii" ? PlyFormat::Ascii : PlyFormat::BinaryLittleEndian);
    return file;
  }
  if (format == "bin") {
    const fs::path file = dir / "scan.bin";
    if (!fs::exists(file)) {
      std::ofstream out(file, std::ios::binary);
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        const float v[4] = {cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z(), cloud.intensity[i]};
        out.write(reinterpret_cast<const char*>(v), sizeof v);
      }
    }
    return file;
  }
  const fs::path file = dir / (format + ".pcd");
  if (!fs::exists(file)) {
    pcl::PointCloud<pcl::PointXYZI> pc;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      pcl::PointXYZI p;
      p.x = cloud.points[i].x(), p.y = cloud.points[i].y(), p.z = cloud.points[i].z(), p.intensity = cloud.intensity[i];
      pc.push_back(p);
    }
    if (format == "pcd-ascii") pcl::io::savePCDFileASCII(file.string(), pc);
    if (format == "pcd-binary") pcl::io::savePCDFileBinary(file.string(), pc);
    if (format == "pcd-compressed") pcl::io::savePCDFileBinaryCompressed(file.string(), pc);
  }
  return file;
}

void BM_ReadScan(benchmark::State& state, const std::string& format) {
  const fs::path file = scanFile(format);
  const auto bytes = static_cast<std::int64_t>(fs::file_size(file));
  std::size_t points = 0;
  for (auto _ : state) {
    const PointCloud cloud = readScan(file);
    points = cloud.size();
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.SetBytesProcessed(state.iterations() * bytes);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(points));
  state.counters["file_MB"] = static_cast<double>(bytes) / 1e6;
}

BENCHMARK_CAPTURE(BM_ReadScan, ply_ascii, std::string("ply-ascii"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReadScan, ply_binary, std::string("ply-binary"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReadScan, pcd_ascii, std::string("pcd-ascii"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReadScan, pcd_binary, std::string("pcd-binary"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReadScan, pcd_compressed, std::string("pcd-compressed"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReadScan, kitti_bin, std::string("bin"))->Unit(benchmark::kMillisecond);

}  // namespace

// With the allocator settings of lidarloc's executables.
int main(int argc, char** argv) {
  lidarloc::keepScanSizedAllocations();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
