// PLY: a strict reader of our own (ascii, binary little and big endian) and the
// CARLA-style writer the simulator uses.
#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/recording/scan_io.h"
#include "pipeline/recording/scan_parsing.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace scan_parsing {
namespace {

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
    case 'f':
      if (prop.size == 4) {
        float v;
        std::memcpy(&v, b, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, b, 8);
        return static_cast<float>(v);
      }
    case 'i':
      if (prop.size == 1) return static_cast<std::int8_t>(b[0]);
      if (prop.size == 2) {
        std::int16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      {
        std::int32_t v;
        std::memcpy(&v, b, 4);
        return static_cast<float>(v);
      }
    default:
      if (prop.size == 1) return static_cast<std::uint8_t>(b[0]);
      if (prop.size == 2) {
        std::uint16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      {
        std::uint32_t v;
        std::memcpy(&v, b, 4);
        return static_cast<float>(v);
      }
  }
}

struct PlyHeader {
  std::string format;
  std::size_t vertices = 0;
  std::vector<PlyProperty> props;
  std::size_t data_offset = 0;  // first byte after end_header
  std::size_t header_lines = 0;
  int x = -1, y = -1, z = -1, intensity = -1, time = -1;  // property indices
  std::size_t stride = 0;                                 // bytes per binary vertex
};

// The header (from the start of the file, which `file` may hold only the start of),
// checked against the file's size before anything is allocated for its vertices.
PlyHeader parsePlyHeader(const fs::path& path, const std::string& file, std::uintmax_t file_size) {
  if (file.compare(0, 3, "ply") != 0) throw InputError(path, 1, "not a PLY file (no 'ply' magic)");
  PlyHeader h;
  std::string& format = h.format;
  std::size_t& vertices = h.vertices;
  std::vector<PlyProperty>& props = h.props;
  std::size_t pos = 0, line_no = 0;
  bool in_vertex = false, seen_vertex = false, header_done = false;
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
      std::string name, count_text, rest;
      ss >> name >> count_text >> rest;
      std::uint64_t count = 0;
      const auto r = std::from_chars(count_text.data(), count_text.data() + count_text.size(), count);
      if (name.empty() || r.ec != std::errc() || r.ptr != count_text.data() + count_text.size() || !rest.empty())
        throw InputError(path, line_no, "malformed element line: '" + line.substr(0, 80) + "'");
      if (name == "vertex") {
        if (seen_vertex) throw InputError(path, line_no, "second vertex element");
        seen_vertex = in_vertex = true;
        vertices = static_cast<std::size_t>(count);
      } else {
        if (!seen_vertex) throw InputError(path, line_no, "element '" + name + "' before vertex is not supported");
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
  h.x = findName(names, {"x"}), h.y = findName(names, {"y"}), h.z = findName(names, {"z"});
  if (h.x < 0 || h.y < 0 || h.z < 0) throw InputError(path, "vertex element lacks x, y or z");
  h.intensity = findName(names, kIntensityNames), h.time = findName(names, kTimeNames);
  if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
    throw InputError(path, "unknown PLY format '" + format.substr(0, 40) + "'");
  for (const auto& prop : props) h.stride += prop.size;
  h.data_offset = pos;
  h.header_lines = line_no;
  // The vertex count is checked against the file size before anything is reserved.
  const std::size_t available = static_cast<std::size_t>(file_size) - pos;
  const bool ascii = format == "ascii";
  // An ascii value takes at least one character and a separator.
  const std::size_t min_vertex_bytes = ascii ? 2 * props.size() : h.stride;
  if ((available + (ascii ? 1 : 0)) / min_vertex_bytes < vertices)
    throw InputError(path,
                     "truncated: header says " + std::to_string(vertices) + " vertices of " +
                         (ascii ? std::to_string(props.size()) + " values" : std::to_string(h.stride) + " bytes") +
                         " but only " + std::to_string(available) + " bytes of data follow");
  return h;
}

// Vertex v's line at p, token by token, into row, naming what is wrong with it; p moves
// past its newline.
void parseVertexTokens(const fs::path& path, const PlyHeader& h, const char*& p, const char* end,
                       std::size_t first_line, std::size_t v, float* row) {
  const std::size_t values = h.props.size();
  const std::size_t first_vertex = first_line - h.header_lines;
  const std::size_t line_no = first_line + v + 1;
  for (std::size_t k = 0; k < values; ++k) {
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    if (p >= end || *p == '\n' || *p == '\r') {
      if (p >= end)
        throw InputError(path, line_no,
                         "truncated: header says " + std::to_string(h.vertices) + " vertices, data ends at vertex " +
                             std::to_string(first_vertex + v));
      throw InputError(path, line_no, "expected " + std::to_string(values) + " values, got " + std::to_string(k));
    }
    if (!parseNumberToken(p, end, row[k]))
      throw InputError(
          path, line_no,
          "not a number: value " + std::to_string(k + 1) + " of vertex " + std::to_string(first_vertex + v));
  }
  while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  if (p < end && *p != '\n') throw InputError(path, line_no, "more than " + std::to_string(values) + " values");
  if (p < end) ++p;
}

// Up to `count` vertices, one a line, from p into cloud; returns how many there were
// before `end`. first_line is the file's line number before p.
std::size_t parseAsciiVertices(const fs::path& path, const PlyHeader& h, const char* file, const char* p,
                               const char* end, std::size_t first_line, std::size_t count, PointCloud& cloud,
                               std::size_t& dropped) {
  const std::size_t values = h.props.size();
  cloud.reserve(count, h.time >= 0);
  RowBatches rows(cloud, {values, h.x, h.y, h.z, h.intensity, h.time}, dropped);
  std::size_t v = 0;
  for (; v < count && p < end; ++v) {
    __builtin_prefetch(p + 1024);  // a line 1 KB on: 2-5 % faster on one core here
    float* row = rows.next();
    if (!parsePlainDecimalLine(file, p, end, values, row)) parseVertexTokens(path, h, p, end, first_line, v, row);
    rows.add();
  }
  rows.finish();
  return v;
}

}  // namespace

ScanHeader readPlyHeader(const fs::path& path) {
  const PlyHeader h = parsePlyHeader(path, readFilePrefix(path, kHeaderBytes), fileSize(path));
  return {h.vertices, h.intensity >= 0, h.time >= 0};
}

PointCloud readPly(const fs::path& path, std::size_t& dropped) {
  const FileBytes bytes(path);
  const std::string& file = bytes.bytes();
  const PlyHeader h = parsePlyHeader(path, file, file.size());
  const std::vector<PlyProperty>& props = h.props;
  const std::size_t vertices = h.vertices;
  const int xi = h.x, yi = h.y, zi = h.z, ii = h.intensity, ti = h.time;
  const bool ascii = h.format == "ascii";
  std::size_t pos = h.data_offset, line_no = h.header_lines;
  std::vector<std::size_t> offsets;
  for (std::size_t k = 0, offset = 0; k < props.size(); offset += props[k].size, ++k) offsets.push_back(offset);
  const std::size_t stride = h.stride;
  PointCloud cloud;
  if (ascii) {
    const char* p = file.data() + pos;
    const char* end = file.data() + file.size();
    const std::vector<LineChunk> chunks = lineChunks(p, end);
    if (chunks.size() > 1) {
      std::size_t chunk_dropped = 0;
      std::optional<PointCloud> parsed =
          parseChunks(chunks, chunk_dropped, [&](const LineChunk& c, PointCloud& part, std::size_t& part_dropped) {
            if (c.first_line >= vertices) return;
            const std::size_t wanted = std::min(vertices - c.first_line, &c == &chunks.back() ? vertices : c.lines);
            if (parseAsciiVertices(path, h, file.data(), c.begin, c.end, line_no + c.first_line, wanted, part,
                                   part_dropped) != wanted)
              throw Error("chunk ends early");
          });
      if (parsed && parsed->size() + chunk_dropped == vertices) {
        dropped += chunk_dropped;
        return std::move(*parsed);
      }
    }
    const std::size_t parsed = parseAsciiVertices(path, h, file.data(), p, end, line_no, vertices, cloud, dropped);
    if (parsed < vertices)
      throw InputError(path, line_no + parsed + 1,
                       "truncated: header says " + std::to_string(vertices) + " vertices, data ends at vertex " +
                           std::to_string(parsed));
  } else {
    const bool swap = h.format == "binary_big_endian";
    const char* body = file.data() + pos;
    auto isFloat32 = [&](int k) { return k < 0 || (props[k].kind == 'f' && props[k].size == 4); };
    if (!swap && isFloat32(xi) && isFloat32(yi) && isFloat32(zi) && isFloat32(ii) && isFloat32(ti)) {
      // float32 little endian, as the simulator and CARLA write: fixed-size loads instead
      // of decoding each value by its type (a third of the time, see the README).
      auto load = [&](const char* vertex, int k) {
        float value;
        std::memcpy(&value, vertex + offsets[k], 4);
        return value;
      };
      PointAppender append(cloud, vertices, ti >= 0);
      for (std::size_t v = 0; v < vertices; ++v) {
        const char* vertex = body + v * stride;
        append.add(load(vertex, xi), load(vertex, yi), load(vertex, zi), ii >= 0 ? load(vertex, ii) : 0.0f,
                   ti >= 0 ? load(vertex, ti) : 0.0f);
      }
      append.finish(dropped);
    } else {
      auto value = [&](const char* vertex, int k) { return plyBinaryValue(vertex + offsets[k], props[k], swap); };
      PointAppender append(cloud, vertices, ti >= 0);
      for (std::size_t v = 0; v < vertices; ++v) {
        const char* vertex = body + v * stride;
        append.add(value(vertex, xi), value(vertex, yi), value(vertex, zi), ii >= 0 ? value(vertex, ii) : 0.0f,
                   ti >= 0 ? value(vertex, ti) : 0.0f);
      }
      append.finish(dropped);
    }
  }
  return cloud;
}

}  // namespace scan_parsing

namespace {
void appendFloat(std::string& out, float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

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
  writeFileAtomically(path, out);
}

}  // namespace lidarloc
