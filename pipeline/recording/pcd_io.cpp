// PCD (ascii, binary, binary_compressed), read by our own code: PCL's reader trusts
// the header and reads out of bounds on crafted SIZE/COUNT or compressed sizes.
// Every header count is 64-bit, range-checked and overflow-checked, and the data
// size it implies is compared with the file size before anything is allocated.

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <lzf.h>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/recording/scan_parsing.h"

namespace lidarloc::scan_parsing {
namespace fs = std::filesystem;
namespace {

// One element of COUNT is at least this many bytes in any field; a COUNT above this
// is not a LIDAR field.
constexpr std::size_t kMaxFieldCount = 1 << 16;
// LZF encodes at most 264 bytes in a 3-byte back-reference: a larger ratio than this
// is a corrupt header, not data.
constexpr std::size_t kMaxLzfRatio = 100;

struct PcdField {
  std::string name;
  std::size_t size = 0;
  char type = 'F';
  std::size_t count = 1;
  std::size_t offset = 0;       // bytes from the start of a point (binary)
  std::size_t value_index = 0;  // first value of the field in an ascii row
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::size_t width = 0, height = 1, points = 0;
  std::size_t point_bytes = 0, values_per_point = 0;
  std::string data;
  std::size_t data_offset = 0;  // byte offset of the first data byte
  std::size_t header_lines = 0;
};

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (pos < line.size()) {
    while (pos < line.size() && (line[pos] == ' ' || line[pos] == '\t')) ++pos;
    const std::size_t begin = pos;
    while (pos < line.size() && line[pos] != ' ' && line[pos] != '\t') ++pos;
    if (pos > begin) out.push_back(line.substr(begin, pos - begin));
  }
  return out;
}

PcdHeader parseHeader(const fs::path& path, const std::string& file) {
  PcdHeader h;
  std::vector<std::string> names;
  std::vector<std::size_t> sizes, counts;
  std::vector<char> types;
  bool have_points = false, have_width = false;
  std::size_t pos = 0, line_no = 0;
  while (pos < file.size()) {
    const std::size_t eol = file.find('\n', pos);
    if (eol == std::string::npos) throw InputError(path, line_no + 1, "header ends before DATA");
    std::string_view line(file.data() + pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> words = tokens(line);
    if (words.empty() || words[0][0] == '#') continue;
    const std::string key(words[0]);
    const std::vector<std::string_view> values(words.begin() + 1, words.end());
    auto count = [&](std::string_view v) {
      std::uint64_t out = 0;
      const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
      if (r.ec == std::errc::result_out_of_range)
        throw InputError(path, line_no, key + ": " + std::string(v.substr(0, 40)) + " is out of range");
      if (r.ec != std::errc() || r.ptr != v.data() + v.size())
        throw InputError(path, line_no, key + ": not a non-negative integer: '" + std::string(v.substr(0, 40)) + "'");
      return static_cast<std::size_t>(out);
    };
    auto single = [&]() {
      if (values.size() != 1)
        throw InputError(path, line_no, key + " takes one value, got " + std::to_string(values.size()));
      return count(values[0]);
    };
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS") {
      names.assign(values.begin(), values.end());
    } else if (key == "SIZE") {
      for (auto v : values) sizes.push_back(count(v));
    } else if (key == "TYPE") {
      for (auto v : values) {
        if (v.size() != 1 || std::string_view("FIU").find(v[0]) == std::string_view::npos)
          throw InputError(path, line_no, "TYPE must be F, I or U, got '" + std::string(v.substr(0, 40)) + "'");
        types.push_back(v[0]);
      }
    } else if (key == "COUNT") {
      for (auto v : values) counts.push_back(count(v));
    } else if (key == "WIDTH") {
      h.width = single();
      have_width = true;
    } else if (key == "HEIGHT") {
      h.height = single();
    } else if (key == "POINTS") {
      h.points = single();
      have_points = true;
    } else if (key == "DATA" && values.size() == 1) {
      h.data = std::string(values[0]);
      h.data_offset = pos;
      h.header_lines = line_no;
      break;
    } else {
      throw InputError(path, line_no,
                       "unknown or malformed PCD header line: '" + std::string(line.substr(0, 80)) + "'");
    }
  }
  if (h.data.empty()) throw InputError(path, "not a PCD file: no DATA line in the header");
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    throw InputError(path, h.header_lines, "DATA must be ascii, binary or binary_compressed, got '" + h.data + "'");
  if (names.empty()) throw InputError(path, "header has no FIELDS");
  if (counts.empty()) counts.assign(names.size(), 1);
  if (sizes.size() != names.size() || types.size() != names.size() || counts.size() != names.size())
    throw InputError(path, "header disagrees with itself: " + std::to_string(names.size()) + " FIELDS but " +
                               std::to_string(sizes.size()) + " SIZE, " + std::to_string(types.size()) + " TYPE, " +
                               std::to_string(counts.size()) + " COUNT entries");
  for (std::size_t i = 0; i < names.size(); ++i) {
    PcdField f{names[i], sizes[i], types[i], counts[i], h.point_bytes, h.values_per_point};
    const bool valid_size =
        f.type == 'F' ? (f.size == 4 || f.size == 8) : (f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8);
    if (!valid_size)
      throw InputError(path, "field '" + f.name + "': SIZE " + std::to_string(f.size) + " is not valid for TYPE " +
                                 f.type + " (F: 4 or 8; I, U: 1, 2, 4 or 8)");
    if (f.count == 0 || f.count > kMaxFieldCount)
      throw InputError(path, "field '" + f.name + "': COUNT " + std::to_string(f.count) + " is outside 1.." +
                                 std::to_string(kMaxFieldCount));
    h.point_bytes += f.size * f.count;  // bounded: at most 8 * 2^16 per field
    h.values_per_point += f.count;
    h.fields.push_back(f);
  }
  if (!have_width) throw InputError(path, "header has no WIDTH");
  const std::size_t grid = checkedProduct(h.width, h.height, path, "WIDTH x HEIGHT");
  if (!have_points) h.points = grid;
  if (h.points != grid)
    throw InputError(path, "header disagrees with itself: POINTS " + std::to_string(h.points) +
                               " but WIDTH x HEIGHT = " + std::to_string(grid));
  for (const char* axis : {"x", "y", "z"})
    if (std::none_of(h.fields.begin(), h.fields.end(), [&](const PcdField& f) { return f.name == axis; }))
      throw InputError(path, std::string("no '") + axis + "' field in FIELDS");
  return h;
}

float binaryValue(const char* p, const PcdField& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      {
        double v;
        std::memcpy(&v, p, 8);
        return static_cast<float>(v);
      }
    case 'I':
      switch (f.size) {
        case 1:
          return static_cast<float>(static_cast<std::int8_t>(*p));
        case 2: {
          std::int16_t v;
          std::memcpy(&v, p, 2);
          return v;
        }
        case 4: {
          std::int32_t v;
          std::memcpy(&v, p, 4);
          return static_cast<float>(v);
        }
        default: {
          std::int64_t v;
          std::memcpy(&v, p, 8);
          return static_cast<float>(v);
        }
      }
    default:
      switch (f.size) {
        case 1:
          return static_cast<float>(static_cast<std::uint8_t>(*p));
        case 2: {
          std::uint16_t v;
          std::memcpy(&v, p, 2);
          return v;
        }
        case 4: {
          std::uint32_t v;
          std::memcpy(&v, p, 4);
          return static_cast<float>(v);
        }
        default: {
          std::uint64_t v;
          std::memcpy(&v, p, 8);
          return static_cast<float>(v);
        }
      }
  }
}

// The fields lidarloc uses: x, y, z and optional intensity and time.
struct UsedFields {
  const PcdField *x, *y, *z, *intensity = nullptr, *time = nullptr;
};

UsedFields usedFields(const PcdHeader& h) {
  std::vector<std::string> names;
  for (const PcdField& f : h.fields) names.push_back(f.name);
  auto at = [&](const std::vector<std::string>& candidates) -> const PcdField* {
    const int i = findName(names, candidates);
    return i < 0 ? nullptr : &h.fields[static_cast<std::size_t>(i)];
  };
  return {at({"x"}), at({"y"}), at({"z"}), at(kIntensityNames), at(kTimeNames)};
}

// Points stored point by point (binary) or field by field (binary_compressed, after
// decompression): value of field f of point i at base + soa_offset(f) + i * stride(f).
template <class Value>
void appendEach(PointCloud& cloud, const PcdHeader& h, const UsedFields& u, Value value, std::size_t& dropped) {
  PointAppender append(cloud, h.points, u.time != nullptr);
  for (std::size_t i = 0; i < h.points; ++i)
    append.add(value(u.x, i), value(u.y, i), value(u.z, i), u.intensity ? value(u.intensity, i) : 0.0f,
               u.time ? value(u.time, i) : 0.0f);
  append.finish(dropped);
}

void appendStored(PointCloud& cloud, const PcdHeader& h, const char* data, bool field_major, std::size_t& dropped) {
  const UsedFields u = usedFields(h);
  auto at = [&h, data, field_major](const PcdField* f, std::size_t i) {
    return field_major ? data + h.points * f->offset + i * f->size * f->count : data + i * h.point_bytes + f->offset;
  };
  auto isFloat32 = [](const PcdField* f) { return !f || (f->type == 'F' && f->size == 4); };
  if (isFloat32(u.x) && isFloat32(u.y) && isFloat32(u.z) && isFloat32(u.intensity) && isFloat32(u.time)) {
    // float32 fields, as PCL and most drivers write: fixed-size loads, without the
    // per-value dispatch by type.
    appendEach(
        cloud, h, u,
        [&](const PcdField* f, std::size_t i) {
          float v;
          std::memcpy(&v, at(f, i), 4);
          return v;
        },
        dropped);
  } else {
    appendEach(
        cloud, h, u, [&](const PcdField* f, std::size_t i) { return binaryValue(at(f, i), *f); }, dropped);
  }
}

void checkBinarySize(const fs::path& path, const PcdHeader& h, std::uintmax_t file_size) {
  const std::size_t available = static_cast<std::size_t>(file_size) - h.data_offset;
  const std::size_t needed = checkedProduct(h.points, h.point_bytes, path, "POINTS x point size");
  if (available < needed)
    throw InputError(path, "truncated: header says " + std::to_string(h.points) + " points of " +
                               std::to_string(h.point_bytes) + " bytes (" + std::to_string(needed) +
                               " bytes) but only " + std::to_string(available) + " bytes of data follow");
}

PointCloud readBinary(const fs::path& path, const PcdHeader& h, const std::string& file, std::size_t& dropped) {
  checkBinarySize(path, h, file.size());
  PointCloud cloud;
  appendStored(cloud, h, file.data() + h.data_offset, false, dropped);
  return cloud;
}

// The compressed block's size, after checking both size words against the file and
// the points. `file` holds at least the header and the size words when they exist.
std::uint32_t checkCompressedSizes(const fs::path& path, const PcdHeader& h, const std::string& file,
                                   std::uintmax_t file_size) {
  const std::size_t available = static_cast<std::size_t>(file_size) - h.data_offset;
  if (available < 8 || file.size() < h.data_offset + 8)
    throw InputError(path, "truncated: binary_compressed data has no size words");
  std::uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, file.data() + h.data_offset, 4);
  std::memcpy(&uncompressed, file.data() + h.data_offset + 4, 4);
  if (available - 8 < compressed)
    throw InputError(path, "truncated: compressed block of " + std::to_string(compressed) + " bytes, only " +
                               std::to_string(available - 8) + " present");
  const std::size_t expected = checkedProduct(h.points, h.point_bytes, path, "POINTS x point size");
  if (uncompressed != expected)
    throw InputError(path, "binary_compressed: uncompressed size " + std::to_string(uncompressed) +
                               " bytes does not match POINTS x point size = " + std::to_string(expected));
  if (expected > kMaxLzfRatio * static_cast<std::size_t>(compressed) + 64)
    throw InputError(path, "binary_compressed: " + std::to_string(compressed) + " compressed bytes cannot hold " +
                               std::to_string(expected) + " bytes of points");
  return compressed;
}

PointCloud readCompressed(const fs::path& path, const PcdHeader& h, const std::string& file, std::size_t& dropped) {
  const std::uint32_t compressed = checkCompressedSizes(path, h, file, file.size());
  const std::size_t expected = h.points * h.point_bytes;  // checked above
  PointCloud cloud;
  if (expected == 0) return cloud;
  std::vector<char> data(expected);
  const unsigned int decoded =
      lzf_decompress(file.data() + h.data_offset + 8, compressed, data.data(), static_cast<unsigned int>(expected));
  if (decoded != expected)
    throw InputError(path, "binary_compressed: corrupt LZF data (decoded " + std::to_string(decoded) + " of " +
                               std::to_string(expected) + " bytes)");
  appendStored(cloud, h, data.data(), true, dropped);
  return cloud;
}

// The rows of [p, end) into cloud (blank lines skipped); returns how many. first_line is
// the file's line number before p; more rows than max_rows is an error.
std::size_t parseAsciiRows(const fs::path& path, const PcdHeader& h, const UsedFields& u, const char* file,
                           const char* p, const char* end, std::size_t first_line, std::size_t max_rows,
                           PointCloud& cloud, std::size_t& dropped) {
  // Reserved for no more rows than the data can hold (a value takes at least one
  // character and a separator).
  const auto available = static_cast<std::size_t>(end - p);
  cloud.reserve(std::min(max_rows, (available + 1) / 2 / h.values_per_point), u.time != nullptr);
  const std::size_t values = h.values_per_point;
  auto index = [](const PcdField* f) { return f ? static_cast<int>(f->value_index) : -1; };
  RowBatches batches(cloud, {values, index(u.x), index(u.y), index(u.z), index(u.intensity), index(u.time)}, dropped);
  std::size_t rows = 0, line_no = first_line;
  while (p < end) {
    ++line_no;
    float* row = batches.next();
    std::size_t n = 0;
    __builtin_prefetch(p + 1024);  // a line 1 KB on: 2-5 % faster on one core here
    if (parsePlainDecimalLine(file, p, end, values, row)) {
      n = values;
    } else {
      while (true) {
        while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
        if (p >= end || *p == '\n') break;
        if (n == values) throw InputError(path, line_no, "more than " + std::to_string(values) + " values in a row");
        if (!parseNumberToken(p, end, row[n]))
          throw InputError(path, line_no, "not a number: value " + std::to_string(n + 1) + " of the row");
        ++n;
      }
      if (p < end) ++p;
    }
    if (n == 0) continue;
    if (n != values)
      throw InputError(path, line_no, "expected " + std::to_string(values) + " values, got " + std::to_string(n));
    if (++rows > max_rows)
      throw InputError(path, line_no, "more rows than the header's POINTS " + std::to_string(h.points));
    batches.add();
  }
  batches.finish();
  return rows;
}

PointCloud readAscii(const fs::path& path, const PcdHeader& h, const std::string& file, std::size_t& dropped) {
  const UsedFields u = usedFields(h);
  const char* begin = file.data() + h.data_offset;
  const char* end = file.data() + file.size();
  const std::vector<LineChunk> chunks = lineChunks(begin, end);
  if (chunks.size() > 1) {
    std::size_t chunk_dropped = 0;
    std::atomic<std::size_t> rows{0};
    std::optional<PointCloud> parsed =
        parseChunks(chunks, chunk_dropped, [&](const LineChunk& c, PointCloud& part, std::size_t& part_dropped) {
          rows += parseAsciiRows(path, h, u, file.data(), c.begin, c.end, h.header_lines + c.first_line, h.points, part,
                                 part_dropped);
        });
    if (parsed && rows == h.points) {
      dropped += chunk_dropped;
      return std::move(*parsed);
    }
  }
  PointCloud cloud;
  const std::size_t rows =
      parseAsciiRows(path, h, u, file.data(), begin, end, h.header_lines, h.points, cloud, dropped);
  if (rows != h.points)
    throw InputError(
        path, "header says POINTS " + std::to_string(h.points) + " but the data has " + std::to_string(rows) + " rows");
  return cloud;
}

}  // namespace

ScanHeader readPcdHeader(const fs::path& path) {
  const std::string start = readFilePrefix(path, kHeaderBytes);
  const std::uintmax_t size = fileSize(path);
  const PcdHeader header = parseHeader(path, start);
  if (header.data == "binary") checkBinarySize(path, header, size);
  if (header.data == "binary_compressed") checkCompressedSizes(path, header, start, size);
  const UsedFields u = usedFields(header);
  return {header.points, u.intensity != nullptr, u.time != nullptr};
}

PointCloud readPcd(const fs::path& path, std::size_t& dropped) {
  const FileBytes bytes(path);
  const std::string& file = bytes.bytes();
  const PcdHeader header = parseHeader(path, file);
  if (header.data == "binary") return readBinary(path, header, file, dropped);
  if (header.data == "binary_compressed") return readCompressed(path, header, file, dropped);
  return readAscii(path, header, file, dropped);
}

}  // namespace lidarloc::scan_parsing

namespace lidarloc {

void writePcd(const std::filesystem::path& path, const PointCloud& cloud) {
  const bool with_time = cloud.hasTime();
  const std::size_t fields = with_time ? 5 : 4;
  const std::string n = std::to_string(cloud.size());
  std::string out = "# .PCD v0.7 - Point Cloud Data file format (written by lidarloc)\nVERSION 0.7\n";
  out += with_time ? "FIELDS x y z intensity time\nSIZE 4 4 4 4 4\nTYPE F F F F F\nCOUNT 1 1 1 1 1\n"
                   : "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n";
  out += "WIDTH " + n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA binary\n";
  const std::size_t header = out.size();
  out.resize(header + cloud.size() * fields * sizeof(float));
  char* p = out.data() + header;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float values[5] = {cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z(), cloud.intensity[i],
                             with_time ? cloud.time[i] : 0.0f};
    std::memcpy(p, values, fields * sizeof(float));
    p += fields * sizeof(float);
  }
  writeFileAtomically(path, out);
}

}  // namespace lidarloc
