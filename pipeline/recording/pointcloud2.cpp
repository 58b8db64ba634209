#include "pipeline/recording/pointcloud2.h"

#include <ros/serialization.h>
#include <ros/time.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "pipeline/recording/cdr.h"

namespace lidarloc::rosmsg {
namespace {

using ros::serialization::IStream;

// sensor_msgs/PointField datatypes.
enum Datatype : std::uint8_t { Int8 = 1, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

std::size_t datatypeSize(std::uint8_t datatype) {
  switch (datatype) {
    case Int8:
    case Uint8:
      return 1;
    case Int16:
    case Uint16:
      return 2;
    case Int32:
    case Uint32:
    case Float32:
      return 4;
    case Float64:
      return 8;
    default:
      return 0;
  }
}

bool isFloat(std::uint8_t datatype) { return datatype == Float32 || datatype == Float64; }

const char* datatypeName(std::uint8_t datatype) {
  static const char* const names[] = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return datatype >= Int8 && datatype <= Float64 ? names[datatype - 1] : "?";
}

double readValue(const std::uint8_t* p, std::uint8_t datatype, bool swap) {
  switch (datatype) {
    case Int8:
      return loadValue<std::int8_t>(p, swap);
    case Uint8:
      return loadValue<std::uint8_t>(p, swap);
    case Int16:
      return loadValue<std::int16_t>(p, swap);
    case Uint16:
      return loadValue<std::uint16_t>(p, swap);
    case Int32:
      return loadValue<std::int32_t>(p, swap);
    case Uint32:
      return loadValue<std::uint32_t>(p, swap);
    case Float32:
      return loadValue<float>(p, swap);
    default:
      return loadValue<double>(p, swap);
  }
}

const PointField* findField(const PointCloud2View& cloud, const char* name) {
  for (const PointField& f : cloud.fields)
    if (f.name == name) return &f;
  return nullptr;
}

const PointField* timeField(const PointCloud2View& cloud) {
  for (const char* name : {"t", "time", "timestamp", "offset_time"})
    if (const PointField* f = findField(cloud, name)) return f;
  return nullptr;
}

const PointField* intensityField(const PointCloud2View& cloud) {
  const PointField* f = findField(cloud, "intensity");
  return f ? f : findField(cloud, "reflectivity");
}

// Point offsets and data length checked so that every read below stays in the data.
void checkLayout(const PointCloud2View& c) {
  for (const PointField& f : c.fields) {
    const std::size_t size = datatypeSize(f.datatype);
    if (size == 0) throw MalformedMessage("field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype));
    if (static_cast<std::uint64_t>(f.offset) + static_cast<std::uint64_t>(size) * std::max<std::uint32_t>(f.count, 1) >
        c.point_step)
      throw MalformedMessage("field '" + f.name + "' (offset " + std::to_string(f.offset) + ", " +
                             std::to_string(f.count) + " x " + datatypeName(f.datatype) +
                             ") does not fit in point_step " + std::to_string(c.point_step));
  }
  for (const char* axis : {"x", "y", "z"}) {
    const PointField* f = findField(c, axis);
    if (!f) throw MalformedMessage(std::string("has no '") + axis + "' field");
    if (!isFloat(f->datatype))
      throw MalformedMessage(std::string("field '") + axis + "' is " + datatypeName(f->datatype) +
                             ", expected float32 or float64");
  }
  if (static_cast<std::uint64_t>(c.width) * c.point_step > c.row_step)
    throw MalformedMessage("row_step " + std::to_string(c.row_step) + " is shorter than width " +
                           std::to_string(c.width) + " x point_step " + std::to_string(c.point_step));
  if (static_cast<std::uint64_t>(c.height) * c.row_step != c.data_size)
    throw MalformedMessage("data holds " + std::to_string(c.data_size) + " bytes, but height " +
                           std::to_string(c.height) + " x row_step " + std::to_string(c.row_step) + " = " +
                           std::to_string(static_cast<std::uint64_t>(c.height) * c.row_step));
}

}  // namespace

PointCloud2View parseRos1PointCloud2(const std::uint8_t* message, std::size_t size) {
  if (size > std::numeric_limits<std::uint32_t>::max()) throw MalformedMessage("larger than 4 GiB");
  IStream s(const_cast<std::uint8_t*>(message), static_cast<std::uint32_t>(size));
  PointCloud2View c;
  try {
    std::uint32_t seq = 0;
    ros::Time stamp;
    s.next(seq);
    s.next(stamp);
    s.next(c.frame_id);
    c.stamp = stamp.toSec();
    s.next(c.height);
    s.next(c.width);
    std::uint32_t field_count = 0;
    s.next(field_count);
    constexpr std::uint32_t kMinFieldBytes = 4 + 4 + 1 + 4;  // empty name, offset, datatype, count
    if (field_count > s.getLength() / kMinFieldBytes)
      throw MalformedMessage("claims " + std::to_string(field_count) + " fields, more than the message holds");
    c.fields.resize(field_count);
    for (PointField& f : c.fields) {
      s.next(f.name);
      s.next(f.offset);
      s.next(f.datatype);
      s.next(f.count);
    }
    std::uint8_t big_endian = 0;
    s.next(big_endian);
    c.big_endian = big_endian != 0;
    s.next(c.point_step);
    s.next(c.row_step);
    std::uint32_t data_size = 0;
    s.next(data_size);
    c.data = s.advance(data_size);
    c.data_size = data_size;
  } catch (const ros::serialization::StreamOverrunException&) {
    throw MalformedMessage("truncated: the message ends inside its header or data");
  }
  checkLayout(c);
  return c;
}

PointCloud2View parseCdrPointCloud2(const std::uint8_t* message, std::size_t size) {
  CdrReader in(message, size);
  PointCloud2View c;
  const std::int32_t sec = in.read<std::int32_t>();
  const std::uint32_t nanosec = in.read<std::uint32_t>();
  c.stamp = sec + nanosec * 1e-9;
  c.frame_id = in.string();
  c.height = in.read<std::uint32_t>();
  c.width = in.read<std::uint32_t>();
  constexpr std::size_t kMinFieldBytes = 4 + 4 + 1 + 4;  // empty name, offset, datatype, count
  c.fields.resize(in.sequenceLength(kMinFieldBytes));
  for (PointField& f : c.fields) {
    f.name = in.string();
    f.offset = in.read<std::uint32_t>();
    f.datatype = in.read<std::uint8_t>();
    f.count = in.read<std::uint32_t>();
  }
  c.big_endian = in.read<std::uint8_t>() != 0;
  c.point_step = in.read<std::uint32_t>();
  c.row_step = in.read<std::uint32_t>();
  c.data_size = in.sequenceLength(1);
  c.data = in.bytes(c.data_size);
  checkLayout(c);
  return c;
}

bool hasTimeField(const PointCloud2View& cloud) { return timeField(cloud) != nullptr; }
bool hasIntensityField(const PointCloud2View& cloud) { return intensityField(cloud) != nullptr; }

std::string describeFields(const PointCloud2View& cloud) {
  std::string s = std::string("x y z as ") + datatypeName(findField(cloud, "x")->datatype);
  if (const PointField* f = intensityField(cloud)) s += ", intensity from '" + f->name + "'";
  if (const PointField* f = timeField(cloud))
    s += ", per-point time from '" + f->name + "' (" + datatypeName(f->datatype) + ", " +
         (isFloat(f->datatype) ? "seconds" : "nanoseconds") + ")";
  if (cloud.big_endian) s += ", big-endian";
  return s;
}

PointCloud decodePoints(const PointCloud2View& c, ScanReadStats& stats) {
  const PointField& fx = *findField(c, "x");
  const PointField& fy = *findField(c, "y");
  const PointField& fz = *findField(c, "z");
  const PointField* fi = intensityField(c);
  const PointField* ft = timeField(c);
  const bool swap = c.big_endian;
  const double time_scale = ft && !isFloat(ft->datatype) ? 1e-9 : 1.0;
  std::optional<double> time_origin;  // absolute float times: the stamp

  PointCloud cloud;
  if (c.points() == 0) return cloud;  // (rows of no points need no visit)
  cloud.reserve(c.points(), ft != nullptr);
  for (std::uint32_t row = 0; row < c.height; ++row) {
    const std::uint8_t* point = c.data + static_cast<std::size_t>(row) * c.row_step;
    for (std::uint32_t col = 0; col < c.width; ++col, point += c.point_step) {
      const Eigen::Vector3f p(static_cast<float>(readValue(point + fx.offset, fx.datatype, swap)),
                              static_cast<float>(readValue(point + fy.offset, fy.datatype, swap)),
                              static_cast<float>(readValue(point + fz.offset, fz.datatype, swap)));
      const double t = ft ? readValue(point + ft->offset, ft->datatype, swap) * time_scale : 0.0;
      if (!p.allFinite() || !std::isfinite(t)) {
        ++stats.dropped_nonfinite;
        continue;
      }
      cloud.points.push_back(p);
      cloud.intensity.push_back(fi ? static_cast<float>(readValue(point + fi->offset, fi->datatype, swap)) : 0.f);
      if (ft) {
        if (!time_origin) time_origin = isFloat(ft->datatype) && std::abs(t) > 1e5 ? c.stamp : 0.0;
        cloud.time.push_back(static_cast<float>(t - *time_origin));
      }
    }
  }
  return cloud;
}

}  // namespace lidarloc::rosmsg
