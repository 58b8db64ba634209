// Reading a scan by its extension, KITTI .bin, and what the format readers share.
#include "pipeline/recording/scan_io.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

#include <fast_float/fast_float.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/recording/scan_parsing.h"

namespace lidarloc {
namespace fs = std::filesystem;

namespace scan_parsing {

const std::vector<std::string> kIntensityNames = {"intensity",        "I",        "i", "reflectance",
                                                  "scalar_intensity", "remission"};
const std::vector<std::string> kTimeNames = {"time", "t", "timestamp", "offset_time"};

int findName(const std::vector<std::string>& names, const std::vector<std::string>& candidates) {
  for (const std::string& c : candidates) {
    const auto it = std::find(names.begin(), names.end(), c);
    if (it != names.end()) return static_cast<int>(it - names.begin());
  }
  return -1;
}

std::uintmax_t fileSize(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "not a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(path, "cannot read its size: " + ec.message());
  return size;
}

namespace {

// The first max_bytes of the file (all of a shorter one) into `data`.
void readPrefixInto(const fs::path& path, std::size_t max_bytes, std::string& data) {
  const std::uintmax_t size = std::min<std::uintmax_t>(fileSize(path), max_bytes);
  noteInput(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open");
  data.resize(static_cast<std::size_t>(size));
  in.read(data.data(), static_cast<std::streamsize>(data.size()));
  if (in.gcount() != static_cast<std::streamsize>(data.size())) throw InputError(path, "read failed");
}

// A scan-sized buffer kept per thread between reads: without it each scan read from a
// read-ahead thread had the kernel map and zero a fresh buffer, a fifth of the run's
// time. Larger files (prior maps) get their own buffer, freed after use.
constexpr std::size_t kKeptBufferBytes = std::size_t{64} << 20;
thread_local std::string t_spare_buffer;

}  // namespace

std::string readFilePrefix(const fs::path& path, std::size_t max_bytes) {
  std::string data;
  readPrefixInto(path, max_bytes, data);
  return data;
}

FileBytes::FileBytes(const fs::path& path) {
  bytes_.swap(t_spare_buffer);
  readPrefixInto(path, std::numeric_limits<std::size_t>::max(), bytes_);
}

FileBytes::~FileBytes() {
  if (bytes_.capacity() <= kKeptBufferBytes && bytes_.capacity() > t_spare_buffer.capacity())
    t_spare_buffer.swap(bytes_);
}

namespace {

bool endsToken(const char* p, const char* end) {
  return p == end || *p == ' ' || *p == '\t' || *p == '\r' || *p == '\n';
}

}  // namespace

bool parseNumberToken(const char*& p, const char* end, double& value) {
  const char* begin = p;
  if (begin < end && *begin == '+') ++begin;  // from_chars takes '-' only
  // fast_float, not std::from_chars: libstdc++ 12's was half the ASCII readers' time.
  // It gives +-inf for values beyond double's range.
  const auto r = fast_float::from_chars(begin, end, value);
  if (r.ec != std::errc() || !endsToken(r.ptr, end)) return false;
  p = r.ptr;
  return true;
}

bool parseNumberToken(const char*& p, const char* end, float& value) {
  double v = 0;
  if (!parseNumberToken(p, end, v)) return false;
  value = static_cast<float>(v);  // beyond float's range: +-inf
  return true;
}

namespace {
// std::count widens every byte to 64 bits (a twentieth of an ASCII run's time); blocks
// of up to 255 bytes let the compiler count in bytes.
std::size_t countNewlines(const char* p, const char* end) {
  std::size_t count = 0;
  while (p < end) {
    const std::size_t block = std::min<std::size_t>(255, static_cast<std::size_t>(end - p));
    unsigned char in_block = 0;
    for (std::size_t i = 0; i < block; ++i) in_block = static_cast<unsigned char>(in_block + (p[i] == '\n'));
    count += in_block;
    p += block;
  }
  return count;
}
}  // namespace

std::vector<LineChunk> lineChunks(const char* begin, const char* end) {
  constexpr std::size_t kChunkBytes = std::size_t{1} << 20;
  std::vector<LineChunk> chunks;
  const auto size = static_cast<std::size_t>(end - begin);
  // On one core, chunks would only add their counting and joining.
  if (size < 2 * kChunkBytes || tbb::this_task_arena::max_concurrency() < 2) return {{begin, end, 0, 0}};
  for (const char* p = begin; p < end;) {
    const char* cut = p + std::min(kChunkBytes, static_cast<std::size_t>(end - p));
    if (cut < end) {
      const void* newline = std::memchr(cut, '\n', static_cast<std::size_t>(end - cut));
      cut = newline ? static_cast<const char*>(newline) + 1 : end;
    }
    chunks.push_back({p, cut, 0, 0});
    p = cut;
  }
  tbb::parallel_for(std::size_t{0}, chunks.size(),
                    [&](std::size_t c) { chunks[c].lines = countNewlines(chunks[c].begin, chunks[c].end); });
  for (std::size_t c = 1; c < chunks.size(); ++c) chunks[c].first_line = chunks[c - 1].first_line + chunks[c - 1].lines;
  return chunks;
}

std::optional<PointCloud> parseChunks(const std::vector<LineChunk>& chunks, std::size_t& dropped,
                                      const ChunkParser& parse) {
  std::vector<PointCloud> parts(chunks.size());
  std::vector<std::size_t> part_dropped(chunks.size(), 0);
  std::atomic<bool> failed{false};
  tbb::parallel_for(std::size_t{0}, chunks.size(), [&](std::size_t c) {
    if (failed) return;
    try {
      parse(chunks[c], parts[c], part_dropped[c]);
    } catch (const std::exception&) {
      failed = true;
    }
  });
  if (failed) return std::nullopt;
  PointCloud cloud;
  std::size_t points = 0;
  for (const PointCloud& part : parts) points += part.size();
  const bool with_time = std::any_of(parts.begin(), parts.end(), [](const PointCloud& p) { return p.hasTime(); });
  cloud.reserve(points, with_time);
  for (std::size_t c = 0; c < parts.size(); ++c) {
    cloud.points.insert(cloud.points.end(), parts[c].points.begin(), parts[c].points.end());
    cloud.intensity.insert(cloud.intensity.end(), parts[c].intensity.begin(), parts[c].intensity.end());
    cloud.time.insert(cloud.time.end(), parts[c].time.begin(), parts[c].time.end());
    dropped += part_dropped[c];
  }
  return cloud;
}

void RowBatches::finish() {
  const RowLayout& l = layout_;
  PointAppender append(cloud_, filled_, l.time >= 0);
  for (const float* row = rows_.data(); row < rows_.data() + filled_ * l.values; row += l.values)
    append.add(row[l.x], row[l.y], row[l.z], l.intensity >= 0 ? row[l.intensity] : 0.0f,
               l.time >= 0 ? row[l.time] : 0.0f);
  append.finish(dropped_);
  filled_ = 0;
}

std::size_t checkedProduct(std::size_t a, std::size_t b, const fs::path& path, const char* what) {
  std::size_t product = 0;
  if (__builtin_mul_overflow(a, b, &product))
    throw InputError(path, std::string(what) + " overflows: " + std::to_string(a) + " x " + std::to_string(b));
  return product;
}

}  // namespace scan_parsing

namespace {

// KITTI .bin: float32 x y z reflectance, nothing else.
std::size_t binPoints(const fs::path& path, std::uintmax_t size) {
  if (size % 16 != 0)
    throw InputError(path,
                     "size " + std::to_string(size) +
                         " bytes is not a multiple of 16 (float32 x y z reflectance): truncated or not a KITTI scan");
  return static_cast<std::size_t>(size / 16);
}

PointCloud readBin(const fs::path& path, std::size_t& dropped) {
  const scan_parsing::FileBytes file(path);
  const std::string& data = file.bytes();
  const std::size_t n = binPoints(path, data.size());
  PointCloud cloud;
  scan_parsing::PointAppender append(cloud, n, false);
  for (std::size_t i = 0; i < n; ++i) {
    float v[4];
    std::memcpy(v, data.data() + 16 * i, 16);
    append.add(v[0], v[1], v[2], v[3], 0.0f);
  }
  append.finish(dropped);
  return cloud;
}

std::string lowerExtension(const fs::path& path) {
  if (!fs::exists(path)) throw InputError(path, "scan file not found");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".bin" && ext != ".pcd" && ext != ".ply")
    throw InputError(path, "unknown scan format '" + ext + "' (expected .pcd, .ply or .bin)");
  return ext;
}

}  // namespace

ScanHeader readScanHeader(const fs::path& path) {
  const std::string ext = lowerExtension(path);
  if (ext == ".pcd") return scan_parsing::readPcdHeader(path);
  if (ext == ".ply") return scan_parsing::readPlyHeader(path);
  return {binPoints(path, scan_parsing::fileSize(path)), true, false};
}

PointCloud readScan(const fs::path& path, ScanReadStats* stats) {
  const std::string ext = lowerExtension(path);
  std::size_t dropped = 0;
  PointCloud cloud;
  if (ext == ".bin")
    cloud = readBin(path, dropped);
  else if (ext == ".pcd")
    cloud = scan_parsing::readPcd(path, dropped);
  else
    cloud = scan_parsing::readPly(path, dropped);
  if (stats) stats->dropped_nonfinite = dropped;
  if (cloud.empty())
    throw InputError(path, dropped ? "empty scan: all " + std::to_string(dropped) + " points are NaN or Inf"
                                   : std::string("empty scan: no points"));
  return cloud;
}

}  // namespace lidarloc
