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

#if defined(__x86_64__)
#include <emmintrin.h>
#endif
#include <fast_float/fast_float.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "pipeline/common/error.h"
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

// Exact in a double: 10^15 < 2^53.
constexpr double kPowersOfTen[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                   1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};

// [-]digits[.digits] with at most 15 digits, the common token: its digits are exact in
// a double, and so is 10^k for k <= 15, so one division gives the correctly rounded
// value, the one fast_float gives (Clinger's fast path), with less work: ASCII PLY
// reads 15 % faster on one core.
bool parsePlainDecimal(const char*& p, const char* end, double& value) {
  const char* q = p;
  const bool negative = q < end && *q == '-';
  if (negative) ++q;
  std::uint64_t mantissa = 0;
  int digits = 0, fraction_digits = 0;
  for (; q < end && static_cast<unsigned char>(*q - '0') < 10; ++q, ++digits)
    mantissa = mantissa * 10 + static_cast<unsigned>(*q - '0');
  if (q < end && *q == '.')
    for (++q; q < end && static_cast<unsigned char>(*q - '0') < 10; ++q, ++digits, ++fraction_digits)
      mantissa = mantissa * 10 + static_cast<unsigned>(*q - '0');
  if (digits == 0 || digits > 15 || !endsToken(q, end)) return false;
  const double magnitude = static_cast<double>(mantissa) / kPowersOfTen[fraction_digits];
  value = negative ? -magnitude : magnitude;
  p = q;
  return true;
}

}  // namespace

bool parseNumberToken(const char*& p, const char* end, double& value) {
  const char* begin = p;
  if (begin < end && *begin == '+') ++begin;  // from_chars takes '-' only
  if (parsePlainDecimal(begin, end, value)) {
    p = begin;
    return true;
  }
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

#if defined(__x86_64__)
namespace {

__m128i loadSixteen(const void* q) { return _mm_loadu_si128(static_cast<const __m128i*>(q)); }

// Bit i set where byte i of the 64 at p is of the class.
struct ByteClasses {
  std::uint64_t space = 0, newline = 0, dot = 0, minus = 0, digit = 0;
};

ByteClasses classifySixtyFourBytes(const char* p) {
  ByteClasses c;
  const __m128i space = _mm_set1_epi8(' '), newline = _mm_set1_epi8('\n'), dot = _mm_set1_epi8('.'),
                minus = _mm_set1_epi8('-'), below_zero = _mm_set1_epi8('0' - 1), above_nine = _mm_set1_epi8('9' + 1);
  for (int block = 0; block < 4; ++block) {
    const __m128i bytes = loadSixteen(p + 16 * block);
    auto bits = [&](__m128i matches) {
      return std::uint64_t{static_cast<std::uint16_t>(_mm_movemask_epi8(matches))} << (16 * block);
    };
    c.space |= bits(_mm_cmpeq_epi8(bytes, space));
    c.newline |= bits(_mm_cmpeq_epi8(bytes, newline));
    c.dot |= bits(_mm_cmpeq_epi8(bytes, dot));
    c.minus |= bits(_mm_cmpeq_epi8(bytes, minus));
    c.digit |= bits(_mm_and_si128(_mm_cmpgt_epi8(bytes, below_zero), _mm_cmplt_epi8(bytes, above_nine)));
  }
  return c;
}

// 16 bytes loaded at kRising + n have their n high bytes set; at kFalling + 16 - n, their
// n low bytes.
constexpr unsigned char kRising[32] = {0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,
                                       0,    0,    0,    0,    0,    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                       0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
constexpr unsigned char kFalling[32] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                        0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0,    0,    0,    0,    0,    0,
                                        0,    0,    0,    0,    0,    0,    0,    0,    0,    0};

// The digits of the `length` (at most 16) characters that end at token_end, as one
// integer: all but a dot `dot` characters into them (-1: no dot).
// The 16 bytes that end with the token are loaded, those before it cleared and the
// digits before the dot moved up a byte onto it, so that the digits end in the top
// byte with zeros below them; then they are added up.
std::uint64_t mantissaOfToken(const char* token_end, int length, int dot) {
  __m128i digits = _mm_xor_si128(loadSixteen(token_end - 16), _mm_set1_epi8('0'));
  digits = _mm_and_si128(digits, loadSixteen(kRising + length));
  const int dot_byte = dot >= 0 ? 16 - length + dot : 0;  // without a dot, byte 0 holds no digit
  const __m128i before_dot = loadSixteen(kFalling + 16 - dot_byte);
  const __m128i through_dot = loadSixteen(kFalling + 15 - dot_byte);
  digits = _mm_or_si128(_mm_andnot_si128(through_dot, digits), _mm_slli_si128(_mm_and_si128(digits, before_dot), 1));
  // Digit pairs, quads and halves added up in 16- and 32-bit lanes (the first digit of a
  // pair is its low byte).
  const __m128i pairs = _mm_add_epi16(_mm_mullo_epi16(_mm_and_si128(digits, _mm_set1_epi16(0xFF)), _mm_set1_epi16(10)),
                                      _mm_srli_epi16(digits, 8));
  const __m128i quads = _mm_madd_epi16(pairs, _mm_set1_epi32(100 | (1 << 16)));
  const __m128i halves = _mm_madd_epi16(_mm_packs_epi32(quads, quads), _mm_set1_epi32(10000 | (1 << 16)));
  const auto first = static_cast<std::uint32_t>(_mm_cvtsi128_si32(halves));
  const auto second = static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_srli_si128(halves, 4)));
  return std::uint64_t{first} * 100000000 + second;
}

}  // namespace
#endif

bool parsePlainDecimalLine(const char* readable, const char*& p, const char* end, std::size_t values, float* row) {
#if defined(__x86_64__)
  // Where the line's bytes are classified at once, every token's bounds are known before
  // any is read: the tokens are read side by side instead of each waiting for the
  // previous one's last digit, and nothing branches on a token's length. ASCII PLY
  // reads about 1.8 times as fast on one core (see the README).
  // The 16 bytes that end with a token are loaded: up to 15 bytes before the line.
  if (end - p < 64 || p - readable < 15 || values == 0 || values > 32) return false;
  const ByteClasses c = classifySixtyFourBytes(p);
  if (c.newline == 0 || (c.newline & 1)) return false;
  const int length = __builtin_ctzll(c.newline);
  const std::uint64_t line = (std::uint64_t{1} << length) - 1;
  const std::uint64_t space = c.space & line, dot = c.dot & line, minus = c.minus & line;
  const std::uint64_t token_starts = ((space << 1) | 1) & line;
  if (((c.digit | space | dot | minus) & line) != line || (space & 1) || (space >> (length - 1)) ||
      (space & (space << 1)) || (minus & ~token_starts))
    return false;
  std::uint64_t spaces_left = space;
  int begin = 0;
  for (std::size_t k = 0; k < values; ++k) {
    const bool last = k + 1 == values;
    if ((spaces_left == 0) != last) return false;  // not `values` tokens
    const int finish = last ? length : __builtin_ctzll(spaces_left);
    spaces_left &= spaces_left - 1;
    const std::uint64_t token_dot = dot & (((std::uint64_t{1} << finish) - 1) & ~((std::uint64_t{1} << begin) - 1));
    const int negative = static_cast<int>((minus >> begin) & 1);
    const int dot_at = token_dot ? __builtin_ctzll(token_dot) : finish;
    const int token_length = finish - begin - negative;
    const int digits = token_dot ? token_length - 1 : token_length;
    if ((token_dot & (token_dot - 1)) || digits == 0 || digits > 15) return false;
    const int fraction_digits = token_dot ? finish - dot_at - 1 : 0;
    // As parsePlainDecimal: exact digits, one correctly rounded division.
    const double magnitude =
        static_cast<double>(mantissaOfToken(p + finish, token_length, token_dot ? dot_at - begin - negative : -1)) /
        kPowersOfTen[fraction_digits];
    row[k] = static_cast<float>(negative ? -magnitude : magnitude);
    begin = finish + 1;
  }
  p += length + 1;
  return true;
#else
  (void)readable, (void)p, (void)end, (void)values, (void)row;
  return false;
#endif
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
  cloud.reserve(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    float v[4];
    std::memcpy(v, data.data() + 16 * i, 16);
    scan_parsing::appendPoint(cloud, v[0], v[1], v[2], v[3], nullptr, dropped);
  }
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
