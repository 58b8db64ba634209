#pragma once
// Reading and writing single scans: PCD (ascii, binary, binary_compressed), PLY
// (ascii, binary little/big endian) and KITTI .bin (float32 x y z reflectance).
// Readers validate everything and throw InputError naming the file.
#include <cstddef>
#include <filesystem>

#include "pipeline/recording/point_cloud.h"

namespace lidarloc {

struct ScanReadStats {
  std::size_t dropped_nonfinite = 0;  // NaN/Inf points removed
};

// Reads a scan by extension (.pcd, .ply, .bin). Non-finite points are dropped and
// counted in stats; an empty scan (no finite point) is an InputError.
PointCloud readScan(const std::filesystem::path& path, ScanReadStats* stats = nullptr);

// What a scan file's header says, read without its points (a KITTI .bin: its size).
struct ScanHeader {
  std::size_t points = 0;  // points stored, non-finite ones included
  bool has_intensity = false;
  bool has_time = false;  // per-point times
};
// The header, checked against the file's size as readScan checks it (the values of
// an ascii body are not read); InputError naming the file.
ScanHeader readScanHeader(const std::filesystem::path& path);

enum class PlyFormat { Ascii, BinaryLittleEndian };

// CARLA-style PLY: x y z I (float), plus "time" when the cloud has per-point times.
// Coordinates are written as given (the caller converts frames).
void writePly(const std::filesystem::path& path, const PointCloud& cloud, PlyFormat format);
// Binary PCD v0.7, x y z intensity (float32), plus "time" when the cloud has per-point
// times; opens in PCL and CloudCompare. Written atomically.
void writePcd(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace lidarloc
