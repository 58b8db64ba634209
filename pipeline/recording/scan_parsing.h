#pragma once
// What the scan readers (scan_io.cpp, pcd_io.cpp, ply_io.cpp, plain_decimal_lines.cpp)
// share: reading a file whole, number tokens, field names and dropping non-finite
// points. Internal to the recording module.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/recording/point_cloud.h"
#include "pipeline/recording/scan_io.h"

namespace lidarloc::scan_parsing {

extern const std::vector<std::string> kIntensityNames;
extern const std::vector<std::string> kTimeNames;

// Index of the first candidate found in names, or -1.
int findName(const std::vector<std::string>& names, const std::vector<std::string>& candidates);

// The whole file, read into a buffer that this thread reuses for the next file;
// InputError when it is not a regular file or cannot be read.
class FileBytes {
 public:
  explicit FileBytes(const std::filesystem::path& path);
  ~FileBytes();
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};
// The first max_bytes of it (all of a shorter file), for its header.
std::string readFilePrefix(const std::filesystem::path& path, std::size_t max_bytes);
std::uintmax_t fileSize(const std::filesystem::path& path);
// Scan headers are far shorter than this.
inline constexpr std::size_t kHeaderBytes = 1 << 20;

// Exact in a double: 10^15 < 2^53.
inline constexpr double kPowersOfTen[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                          1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};

// Parses the number at p (a decimal, "nan" or "inf", optionally signed) that ends at
// whitespace or `end`, and moves p past it. False when the token is not a number.
// Values beyond float's range become +-inf (dropped later as non-finite).
bool parseNumberToken(const char*& p, const char* end, float& value);
// The same as a correctly rounded double.
bool parseNumberToken(const char*& p, const char* end, double& value);

// A line of exactly `values` plain decimals at p ("-12.5 3 .25\n": single spaces, each
// [-]digits[.digits] with at most 15 digits, no exponent, at most 63 bytes), read into
// row in one pass over its bytes, as parseNumberToken would read each; p moves past the
// newline. Bytes from `readable` (15 before p suffice) to `end` may be read. False, with nothing
// moved, for any other line: the caller then reads it token by token, which reports
// what is wrong with it.
bool parsePlainDecimalLine(const char* readable, const char*& p, const char* end, std::size_t values, float* row);
// It reads with the fastest of these the CPU has (x86-64 only; tests read with each):
// SSE2; for lines of up to 8 values AVX2 (Haswell, Zen and later) and AVX-512 with VBMI2
// and VPOPCNTDQ (Ice Lake, Zen 4 and later). All in plain_decimal_lines.cpp. Built
// without them (another CPU, or the CMake option LIDARLOC_PORTABLE_LINE_READER), it
// returns false for every line.
enum class LineReader { kSse2, kAvx2, kAvx512 };
// Whether the reader is built and the CPU runs it.
bool lineReaderAvailable(LineReader reader);
// With a reader lineReaderAvailable() names.
bool parsePlainDecimalLine(LineReader reader, const char* readable, const char*& p, const char* end, std::size_t values,
                           float* row);

// ASCII bodies are parsed in parallel, in chunks that start at line starts.
struct LineChunk {
  const char* begin;
  const char* end;
  std::size_t first_line;  // lines of the body before this chunk
  std::size_t lines;       // lines ended by '\n' in it (a last line without one not counted)
};
// [begin, end) in chunks of about a megabyte, their lines counted; one chunk when the
// body is smaller than two or this thread's task arena has one thread.
std::vector<LineChunk> lineChunks(const char* begin, const char* end);
// The cloud of parse(chunk, part, dropped) over every chunk, run in parallel and joined
// in order. nullopt when any chunk throws: the caller then parses the body in one
// piece, which names the first bad line as it always did.
using ChunkParser = std::function<void(const LineChunk& chunk, PointCloud& part, std::size_t& dropped)>;
std::optional<PointCloud> parseChunks(const std::vector<LineChunk>& chunks, std::size_t& dropped,
                                      const ChunkParser& parse);

// Appends points to a cloud, dropping (and counting) those with a non-finite coordinate
// and reading a non-finite intensity as 0. Room for `count` points is made up front and
// each point written in place, the end moving on past finite ones only: no push_back's
// capacity check and no branch a point (a binary scan reads in about half the time).
// At most `count` add()s; finish() trims the cloud to the points kept.
class PointAppender {
 public:
  PointAppender(PointCloud& cloud, std::size_t count, bool with_time) : cloud_(cloud), first_(cloud.size()) {
    cloud.points.resize(first_ + count);
    cloud.intensity.resize(first_ + count);
    if (with_time) cloud.time.resize(first_ + count);
    point_ = cloud.points.data() + first_;
    intensity_ = cloud.intensity.data() + first_;
    time_ = with_time ? cloud.time.data() + first_ : nullptr;
  }
  void add(float x, float y, float z, float intensity, float time) {
    point_[kept_] = {x, y, z};
    intensity_[kept_] = std::isfinite(intensity) ? intensity : 0.0f;
    if (time_) time_[kept_] = time;
    ++added_;
    kept_ += std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
  }
  // Adds the points dropped to `dropped`.
  void finish(std::size_t& dropped) {
    dropped += added_ - kept_;
    cloud_.points.resize(first_ + kept_);
    cloud_.intensity.resize(first_ + kept_);
    if (time_) cloud_.time.resize(first_ + kept_);
  }

 private:
  PointCloud& cloud_;
  const std::size_t first_;
  Eigen::Vector3f* point_;
  float* intensity_;
  float* time_;
  std::size_t added_ = 0, kept_ = 0;
};

// Rows of `values` floats: x, y and z at those indices, intensity and time where their
// index is not negative.
struct RowLayout {
  std::size_t values;
  int x, y, z, intensity, time;
};
// The ASCII readers' rows, read a batch at a time into a small buffer and each batch
// appended to the cloud in one pass (PointAppender), so that no point is appended
// between the parsing of two lines.
class RowBatches {
 public:
  RowBatches(PointCloud& cloud, const RowLayout& layout, std::size_t& dropped)
      : cloud_(cloud), layout_(layout), dropped_(dropped), rows_(kRows * layout.values) {}
  // Where the next row is read to; add() once it is.
  float* next() { return rows_.data() + filled_ * layout_.values; }
  void add() {
    if (++filled_ == kRows) finish();
  }
  // Appends the rows read since the last batch; call once after the last row.
  void finish();

 private:
  static constexpr std::size_t kRows = 256;
  PointCloud& cloud_;
  const RowLayout layout_;
  std::size_t& dropped_;
  std::vector<float> rows_;
  std::size_t filled_ = 0;
};

// a * b, or InputError naming the file and what overflowed.
std::size_t checkedProduct(std::size_t a, std::size_t b, const std::filesystem::path& path, const char* what);

// Readers of one format. Each validates the header against the file size before it
// allocates anything sized by the header.
PointCloud readPcd(const std::filesystem::path& path, std::size_t& dropped);
PointCloud readPly(const std::filesystem::path& path, std::size_t& dropped);
ScanHeader readPcdHeader(const std::filesystem::path& path);
ScanHeader readPlyHeader(const std::filesystem::path& path);

}  // namespace lidarloc::scan_parsing
