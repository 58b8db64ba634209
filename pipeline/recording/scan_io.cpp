#include "pipeline/recording/scan_io.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/common/error.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

const std::vector<std::string> kIntensityNames = {"intensity", "I", "i", "reflectance", "scalar_intensity", "remission"};
const std::vector<std::string> kTimeNames = {"time", "t", "timestamp", "offset_time"};

int findName(const std::vector<std::string>& names, const std::vector<std::string>& candidates) {
  for (const std::string& c : candidates) {
    const auto it = std::find(names.begin(), names.end(), c);
    if (it != names.end()) return static_cast<int>(it - names.begin());
  }
  return -1;
}

// Appends a point unless it is non-finite (then counts it).
void appendPoint(PointCloud& cloud, float x, float y, float z, float intensity, const float* time,
                 std::size_t& dropped) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
    ++dropped;
    return;
  }
  cloud.points.emplace_back(x, y, z);
  cloud.intensity.push_back(std::isfinite(intensity) ? intensity : 0.0f);
  if (time) cloud.time.push_back(*time);
}

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open");
  std::string data;
  in.seekg(0, std::ios::end);
  data.resize(static_cast<std::size_t>(in.tellg()));
  in.seekg(0);
  in.read(data.data(), static_cast<std::streamsize>(data.size()));
  if (!in) throw InputError(path, "read failed");
  return data;
}

// ---------------------------------------------------------------- KITTI .bin
PointCloud readBin(const fs::path& path, std::size_t& dropped) {
  const std::string data = readAll(path);
  if (data.size() % 16 != 0)
    throw InputError(path, "size " + std::to_string(data.size()) +
                               " bytes is not a multiple of 16 (float32 x y z reflectance): truncated or not a KITTI scan");
  const std::size_t n = data.size() / 16;
  PointCloud cloud;
  cloud.reserve(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    float v[4];
    std::memcpy(v, data.data() + 16 * i, 16);
    appendPoint(cloud, v[0], v[1], v[2], v[3], nullptr, dropped);
  }
  return cloud;
}

// ---------------------------------------------------------------- PCD
// We check the header against the data ourselves (PCL accepts some inconsistent
// files silently), then let PCL decode the data, including binary_compressed.
struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  std::size_t width = 0, height = 1, points = 0;
  std::string data;
  std::size_t data_offset = 0;  // byte offset of the first data byte
  std::size_t header_lines = 0;
};

PcdHeader parsePcdHeader(const fs::path& path, const std::string& file) {
  PcdHeader h;
  bool have_points = false, have_width = false;
  std::size_t pos = 0, line_no = 0;
  while (pos < file.size()) {
    const std::size_t eol = file.find('\n', pos);
    if (eol == std::string::npos) throw InputError(path, line_no + 1, "header ends before DATA");
    std::string line = file.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    std::vector<std::string> values;
    for (std::string v; ss >> v;) values.push_back(v);
    auto toInt = [&](const std::string& v) {
      std::size_t out = 0;
      const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
      if (r.ec != std::errc() || r.ptr != v.data() + v.size())
        throw InputError(path, line_no, key + ": not a non-negative integer: '" + v + "'");
      return out;
    };
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS") {
      h.fields = values;
    } else if (key == "SIZE") {
      for (auto& v : values) h.sizes.push_back(static_cast<int>(toInt(v)));
    } else if (key == "TYPE") {
      for (auto& v : values) {
        if (v.size() != 1 || std::string("FIU").find(v[0]) == std::string::npos)
          throw InputError(path, line_no, "TYPE must be F, I or U, got '" + v + "'");
        h.types.push_back(v[0]);
      }
    } else if (key == "COUNT") {
      for (auto& v : values) h.counts.push_back(static_cast<int>(toInt(v)));
    } else if (key == "WIDTH" && values.size() == 1) {
      h.width = toInt(values[0]);
      have_width = true;
    } else if (key == "HEIGHT" && values.size() == 1) {
      h.height = toInt(values[0]);
    } else if (key == "POINTS" && values.size() == 1) {
      h.points = toInt(values[0]);
      have_points = true;
    } else if (key == "DATA" && values.size() == 1) {
      h.data = values[0];
      h.data_offset = pos;
      h.header_lines = line_no;
      break;
    } else {
      throw InputError(path, line_no, "unknown or malformed PCD header line: '" + line + "'");
    }
  }
  if (h.data.empty()) throw InputError(path, "not a PCD file: no DATA line in the header");
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    throw InputError(path, h.header_lines, "DATA must be ascii, binary or binary_compressed, got '" + h.data + "'");
  if (h.fields.empty()) throw InputError(path, "header has no FIELDS");
  if (h.counts.empty()) h.counts.assign(h.fields.size(), 1);
  if (h.sizes.size() != h.fields.size() || h.types.size() != h.fields.size() || h.counts.size() != h.fields.size())
    throw InputError(path, "header disagrees with itself: " + std::to_string(h.fields.size()) + " FIELDS but " +
                               std::to_string(h.sizes.size()) + " SIZE, " + std::to_string(h.types.size()) +
                               " TYPE, " + std::to_string(h.counts.size()) + " COUNT entries");
  if (!have_width) throw InputError(path, "header has no WIDTH");
  if (!have_points) h.points = h.width * h.height;
  if (h.points != h.width * h.height)
    throw InputError(path, "header disagrees with itself: POINTS " + std::to_string(h.points) + " but WIDTH x HEIGHT = " +
                               std::to_string(h.width * h.height));
  for (const char* axis : {"x", "y", "z"})
    if (std::find(h.fields.begin(), h.fields.end(), axis) == h.fields.end())
      throw InputError(path, std::string("no '") + axis + "' field in FIELDS");
  return h;
}

void checkPcdData(const fs::path& path, const PcdHeader& h, const std::string& file) {
  std::size_t point_bytes = 0, values_per_point = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    point_bytes += static_cast<std::size_t>(h.sizes[i]) * h.counts[i];
    values_per_point += h.counts[i];
  }
  const std::size_t available = file.size() - h.data_offset;
  if (h.data == "binary") {
    if (available < h.points * point_bytes)
      throw InputError(path, "truncated: header says " + std::to_string(h.points) + " points of " +
                                 std::to_string(point_bytes) + " bytes (" + std::to_string(h.points * point_bytes) +
                                 " bytes) but only " + std::to_string(available) + " bytes of data follow");
  } else if (h.data == "binary_compressed") {
    if (available < 8) throw InputError(path, "truncated: binary_compressed data has no size words");
    std::uint32_t compressed = 0;
    std::memcpy(&compressed, file.data() + h.data_offset, 4);
    if (available - 8 < compressed)
      throw InputError(path, "truncated: compressed block of " + std::to_string(compressed) + " bytes, only " +
                                 std::to_string(available - 8) + " present");
  } else {
    std::size_t pos = h.data_offset, rows = 0, line_no = h.header_lines;
    while (pos < file.size()) {
      std::size_t eol = file.find('\n', pos);
      if (eol == std::string::npos) eol = file.size();
      ++line_no;
      std::istringstream ss(file.substr(pos, eol - pos));
      std::size_t n = 0;
      for (std::string v; ss >> v;) ++n;
      pos = eol + 1;
      if (n == 0) continue;
      if (n != values_per_point)
        throw InputError(path, line_no, "expected " + std::to_string(values_per_point) + " values, got " +
                                            std::to_string(n));
      ++rows;
    }
    if (rows != h.points)
      throw InputError(path, "header says POINTS " + std::to_string(h.points) + " but the data has " +
                                 std::to_string(rows) + " rows");
  }
}

float fieldValue(const std::uint8_t* p, const pcl::PCLPointField& f) {
  switch (f.datatype) {
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT64: { double v; std::memcpy(&v, p, 8); return static_cast<float>(v); }
    case pcl::PCLPointField::INT8: return static_cast<float>(*reinterpret_cast<const std::int8_t*>(p));
    case pcl::PCLPointField::UINT8: return static_cast<float>(*p);
    case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, p, 4); return static_cast<float>(v); }
    case pcl::PCLPointField::UINT32: { std::uint32_t v; std::memcpy(&v, p, 4); return static_cast<float>(v); }
    default: return std::nanf("");
  }
}

PointCloud readPcd(const fs::path& path, std::size_t& dropped) {
  const std::string file = readAll(path);
  const PcdHeader header = parsePcdHeader(path, file);
  checkPcdData(path, header, file);

  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path.string(), blob) < 0) throw InputError(path, "PCL could not decode the PCD data");
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (n != header.points)
    throw InputError(path, "decoded " + std::to_string(n) + " points but the header says " +
                               std::to_string(header.points));

  std::vector<std::string> names;
  for (const auto& f : blob.fields) names.push_back(f.name);
  const auto field = [&](const std::string& name) { return blob.fields[findName(names, {name})]; };
  const pcl::PCLPointField fx = field("x"), fy = field("y"), fz = field("z");
  const int ii = findName(names, kIntensityNames), ti = findName(names, kTimeNames);
  PointCloud cloud;
  cloud.reserve(n, ti >= 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = blob.data.data() + i * blob.point_step;
    const float t = ti >= 0 ? fieldValue(p + blob.fields[ti].offset, blob.fields[ti]) : 0.0f;
    appendPoint(cloud, fieldValue(p + fx.offset, fx), fieldValue(p + fy.offset, fy), fieldValue(p + fz.offset, fz),
                ii >= 0 ? fieldValue(p + blob.fields[ii].offset, blob.fields[ii]) : 0.0f, ti >= 0 ? &t : nullptr,
                dropped);
  }
  return cloud;
}

// ---------------------------------------------------------------- PLY
// A strict reader of our own: it reports the line (ASCII) or byte count where a file
// goes wrong and reads 120k-point CARLA sweeps much faster than a callback parser.
struct PlyProperty {
  std::string name;
  int size = 4;
  char kind = 'f';  // f float, i signed, u unsigned
};

int plyTypeSize(const std::string& t, char& kind) {
  if (t == "float" || t == "float32") return kind = 'f', 4;
  if (t == "double" || t == "float64") return kind = 'f', 8;
  if (t == "char" || t == "int8") return kind = 'i', 1;
  if (t == "uchar" || t == "uint8") return kind = 'u', 1;
  if (t == "short" || t == "int16") return kind = 'i', 2;
  if (t == "ushort" || t == "uint16") return kind = 'u', 2;
  if (t == "int" || t == "int32") return kind = 'i', 4;
  if (t == "uint" || t == "uint32") return kind = 'u', 4;
  return 0;
}

float plyBinaryValue(const char* p, const PlyProperty& prop, bool swap) {
  char b[8];
  std::memcpy(b, p, prop.size);
  if (swap) std::reverse(b, b + prop.size);
  switch (prop.kind) {
    case 'f': if (prop.size == 4) { float v; std::memcpy(&v, b, 4); return v; } else { double v; std::memcpy(&v, b, 8); return static_cast<float>(v); }
    case 'i':
      if (prop.size == 1) return static_cast<std::int8_t>(b[0]);
      if (prop.size == 2) { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      { std::int32_t v; std::memcpy(&v, b, 4); return static_cast<float>(v); }
    default:
      if (prop.size == 1) return static_cast<std::uint8_t>(b[0]);
      if (prop.size == 2) { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      { std::uint32_t v; std::memcpy(&v, b, 4); return static_cast<float>(v); }
  }
}

PointCloud readPly(const fs::path& path, std::size_t& dropped) {
  const std::string file = readAll(path);
  if (file.compare(0, 3, "ply") != 0) throw InputError(path, 1, "not a PLY file (no 'ply' magic)");
  std::string format;
  std::size_t vertices = 0, pos = 0, line_no = 0;
  bool in_vertex = false, seen_vertex = false, header_done = false;
  std::vector<PlyProperty> props;
  while (pos < file.size()) {
    const std::size_t eol = file.find('\n', pos);
    if (eol == std::string::npos) break;
    std::string line = file.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "ply" || key == "comment" || key == "obj_info" || key.empty()) continue;
    if (key == "format") {
      ss >> format;
    } else if (key == "element") {
      std::string name;
      long long count = -1;
      ss >> name >> count;
      if (count < 0) throw InputError(path, line_no, "malformed element line: '" + line + "'");
      if (name == "vertex") {
        if (seen_vertex) throw InputError(path, line_no, "second vertex element");
        seen_vertex = in_vertex = true;
        vertices = static_cast<std::size_t>(count);
      } else {
        if (!seen_vertex)
          throw InputError(path, line_no, "element '" + name + "' before vertex is not supported");
        in_vertex = false;
      }
    } else if (key == "property") {
      std::string type, name;
      ss >> type >> name;
      if (!in_vertex) continue;
      if (type == "list") throw InputError(path, line_no, "list property in vertex element is not supported");
      PlyProperty prop;
      prop.name = name;
      prop.size = plyTypeSize(type, prop.kind);
      if (prop.size == 0 || name.empty()) throw InputError(path, line_no, "unknown property type '" + type + "'");
      props.push_back(prop);
    } else if (key == "end_header") {
      header_done = true;
      break;
    } else {
      throw InputError(path, line_no, "unknown PLY header line: '" + line + "'");
    }
  }
  if (!header_done) throw InputError(path, "header has no end_header (truncated or not a PLY file)");
  if (!seen_vertex) throw InputError(path, "no vertex element");
  std::vector<std::string> names;
  for (const auto& p : props) names.push_back(p.name);
  const int xi = findName(names, {"x"}), yi = findName(names, {"y"}), zi = findName(names, {"z"});
  if (xi < 0 || yi < 0 || zi < 0) throw InputError(path, "vertex element lacks x, y or z");
  const int ii = findName(names, kIntensityNames), ti = findName(names, kTimeNames);

  PointCloud cloud;
  cloud.reserve(vertices, ti >= 0);
  std::vector<float> row(props.size());
  if (format == "ascii") {
    const char* p = file.data() + pos;
    const char* end = file.data() + file.size();
    for (std::size_t v = 0; v < vertices; ++v) {
      ++line_no;
      for (std::size_t k = 0; k < props.size(); ++k) {
        while (p < end && (*p == ' ' || *p == '\t')) ++p;
        if (p >= end || *p == '\n' || *p == '\r') {
          if (p >= end)
            throw InputError(path, line_no, "truncated: header says " + std::to_string(vertices) +
                                                " vertices, data ends at vertex " + std::to_string(v));
          throw InputError(path, line_no, "expected " + std::to_string(props.size()) + " values, got " +
                                              std::to_string(k));
        }
        float value = 0;
        const auto r = std::from_chars(p, end, value);
        if (r.ec == std::errc::result_out_of_range) {
          value = std::numeric_limits<float>::infinity();
        } else if (r.ec != std::errc()) {
          // from_chars does not take "nan"/"inf" spelled by other writers; strtof does.
          char* e = nullptr;
          value = std::strtof(p, &e);
          if (e == p) throw InputError(path, line_no, "not a number in vertex " + std::to_string(v));
          p = e;
          row[k] = value;
          continue;
        }
        p = r.ptr;
        row[k] = value;
      }
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p < end && *p != '\n')
        throw InputError(path, line_no, "more than " + std::to_string(props.size()) + " values");
      if (p < end) ++p;
      const float t = ti >= 0 ? row[ti] : 0.0f;
      appendPoint(cloud, row[xi], row[yi], row[zi], ii >= 0 ? row[ii] : 0.0f, ti >= 0 ? &t : nullptr, dropped);
    }
  } else if (format == "binary_little_endian" || format == "binary_big_endian") {
    std::size_t stride = 0;
    std::vector<std::size_t> offsets;
    for (const auto& prop : props) offsets.push_back(stride), stride += prop.size;
    const std::size_t available = file.size() - pos;
    if (available < vertices * stride)
      throw InputError(path, "truncated: header says " + std::to_string(vertices) + " vertices of " +
                                 std::to_string(stride) + " bytes but only " + std::to_string(available) +
                                 " bytes of data follow");
    const bool swap = format == "binary_big_endian";
    for (std::size_t v = 0; v < vertices; ++v) {
      const char* base = file.data() + pos + v * stride;
      for (std::size_t k = 0; k < props.size(); ++k) row[k] = plyBinaryValue(base + offsets[k], props[k], swap);
      const float t = ti >= 0 ? row[ti] : 0.0f;
      appendPoint(cloud, row[xi], row[yi], row[zi], ii >= 0 ? row[ii] : 0.0f, ti >= 0 ? &t : nullptr, dropped);
    }
  } else {
    throw InputError(path, "unknown PLY format '" + format + "'");
  }
  return cloud;
}

void appendFloat(std::string& out, float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

PointCloud readScan(const fs::path& path, ScanReadStats* stats) {
  if (!fs::exists(path)) throw InputError(path, "scan file not found");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  std::size_t dropped = 0;
  PointCloud cloud;
  if (ext == ".bin")
    cloud = readBin(path, dropped);
  else if (ext == ".pcd")
    cloud = readPcd(path, dropped);
  else if (ext == ".ply")
    cloud = readPly(path, dropped);
  else
    throw InputError(path, "unknown scan format '" + ext + "' (expected .pcd, .ply or .bin)");
  if (stats) stats->dropped_nonfinite = dropped;
  if (cloud.empty())
    throw InputError(path, dropped ? "empty scan: all " + std::to_string(dropped) + " points are NaN or Inf"
                                   : std::string("empty scan: no points"));
  return cloud;
}

void writePly(const fs::path& path, const PointCloud& cloud, PlyFormat format) {
  const bool with_time = cloud.hasTime();
  std::string out;
  out.reserve(64 + cloud.size() * (format == PlyFormat::Ascii ? 48 : 20));
  out += "ply\nformat ";
  out += format == PlyFormat::Ascii ? "ascii 1.0\n" : "binary_little_endian 1.0\n";
  out += "element vertex " + std::to_string(cloud.size()) + "\n";
  out += "property float32 x\nproperty float32 y\nproperty float32 z\nproperty float32 I\n";
  if (with_time) out += "property float32 time\n";
  out += "end_header\n";
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float values[5] = {cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z(), cloud.intensity[i],
                             with_time ? cloud.time[i] : 0.0f};
    const int count = with_time ? 5 : 4;
    if (format == PlyFormat::Ascii) {
      for (int k = 0; k < count; ++k) {
        if (k) out += ' ';
        appendFloat(out, values[k]);
      }
      out += '\n';
    } else {
      out.append(reinterpret_cast<const char*>(values), count * sizeof(float));
    }
  }
  const fs::path tmp = path.string() + ".partial";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw Error("cannot write " + tmp.string());
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
    if (!f) throw Error("write failed: " + tmp.string());
  }
  fs::rename(tmp, path);
}

}  // namespace lidarloc
