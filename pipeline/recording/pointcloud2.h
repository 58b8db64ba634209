#pragma once
// sensor_msgs/PointCloud2 as ROS1 or ROS2 (CDR) serializes it: the message parsed and
// its layout checked against its own length (fields inside point_step, row_step and data length
// consistent), then its points decoded into lidarloc's PointCloud. Any field layout:
// x y z as float32 or float64, intensity or reflectivity of any type, per-point times
// (t, time, timestamp, offset_time), padding and either byte order.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc::rosmsg {

// A value of type T at p, its bytes reversed when swap (data of the other byte order).
template <typename T>
T loadValue(const std::uint8_t* p, bool swap) {
  std::uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

// What is wrong with a message; the caller names the bag, topic and message.
class MalformedMessage : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PointField {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;  // sensor_msgs/PointField: 1 INT8 ... 7 FLOAT32, 8 FLOAT64
  std::uint32_t count = 0;
};

// A parsed message; data points into the caller's buffer.
struct PointCloud2View {
  double stamp = 0;  // header.stamp [s]
  std::string frame_id;
  std::uint32_t height = 0, width = 0, point_step = 0, row_step = 0;
  bool big_endian = false;
  std::vector<PointField> fields;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;

  std::size_t points() const { return static_cast<std::size_t>(height) * width; }
};

// Throws MalformedMessage saying what is wrong (truncated, fields outside a point,
// point_step / row_step disagreeing with the data length, no float x y z).
PointCloud2View parseRos1PointCloud2(const std::uint8_t* message, std::size_t size);
PointCloud2View parseCdrPointCloud2(const std::uint8_t* message, std::size_t size);

// How a cloud's fields are read, for the recording's conventions.
std::string describeFields(const PointCloud2View& cloud);
bool hasTimeField(const PointCloud2View& cloud);
bool hasIntensityField(const PointCloud2View& cloud);

// The points with finite x y z and time (the others counted in stats), intensity from
// "intensity" (else "reflectivity", else 0), and per-point times in seconds relative to
// header.stamp: integer fields are nanoseconds, float fields seconds, and float times
// beyond 1e5 s are absolute (their stamp is subtracted).
PointCloud decodePoints(const PointCloud2View& cloud, ScanReadStats& stats);

}  // namespace lidarloc::rosmsg
