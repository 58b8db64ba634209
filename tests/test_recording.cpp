// Readers of every layout and format, and every bad-input case they must reject.
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>

#include "pipeline/common/error.h"
#include "pipeline/geometry/carla.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "pipeline/recording/scan_io.h"
#include "pipeline/recording/scan_parsing.h"
#include "pipeline/recording/scan_read_ahead.h"
#include "pipeline/recording/thesis_pairs.h"
#include "tests/test_support.h"

using namespace lidarloc;
namespace fs = std::filesystem;

namespace {

PointCloud makeCloud(std::size_t n, bool with_time) {
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.points.emplace_back(0.5f * i, -0.25f * i, 1.0f + 0.125f * i);
    c.intensity.push_back(0.01f * i);
    if (with_time) c.time.push_back(-0.1f + 0.001f * i);
  }
  return c;
}

void writeText(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << s;
}

// Expects an InputError whose message contains every fragment.
template <typename Fn>
void expectInputError(Fn&& fn, std::initializer_list<std::string> fragments) {
  try {
    fn();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    for (const std::string& f : fragments)
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << "'" << e.what() << "' lacks '" << f << "'";
  }
}

std::string pcdHeader(const std::string& data, std::size_t points, const std::string& extra = "") {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH " +
         std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n" + extra + "POINTS " + std::to_string(points) +
         "\nDATA " + data + "\n";
}

void expectSameCloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.hasTime(), b.hasTime());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.points[i], b.points[i]);
    EXPECT_EQ(a.intensity[i], b.intensity[i]);
    if (a.hasTime()) {
      EXPECT_EQ(a.time[i], b.time[i]);
    }
  }
}

}  // namespace

// ------------------------------------------------------------------ PLY
TEST(ScanIo, PlyAsciiAndBinaryRoundTripExactly) {
  const fs::path dir = test::scratchDir();
  for (bool with_time : {false, true}) {
    const PointCloud cloud = makeCloud(50, with_time);
    writePly(dir / "a.ply", cloud, PlyFormat::Ascii);
    writePly(dir / "b.ply", cloud, PlyFormat::BinaryLittleEndian);
    expectSameCloud(readScan(dir / "a.ply"), cloud);
    expectSameCloud(readScan(dir / "b.ply"), cloud);
  }
  EXPECT_NE(test::readText(dir / "a.ply").find("property float32 I\n"), std::string::npos);
}

// Bodies of several megabytes are parsed in parallel chunks: the same cloud, and an
// error names the same line as a parse in one piece would.
TEST(ScanIo, LargeAsciiBodiesParseInChunksWithExactErrors) {
  const fs::path dir = test::scratchDir();
  const std::size_t n = 150000;  // about 6 MB of ASCII PLY: several chunks
  const PointCloud cloud = makeCloud(n, true);
  writePly(dir / "big.ply", cloud, PlyFormat::Ascii);
  ASSERT_GT(fs::file_size(dir / "big.ply"), std::uintmax_t{4} << 20);
  expectSameCloud(readScan(dir / "big.ply"), cloud);
  writePcd(dir / "big.pcd", cloud);
  pcl::PointCloud<pcl::PointXYZI> pcl_cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(dir.string() + "/big.pcd", pcl_cloud), 0);
  ASSERT_EQ(pcl::io::savePCDFileASCII(dir.string() + "/ascii.pcd", pcl_cloud), 0);
  const PointCloud from_pcd = readScan(dir / "ascii.pcd");
  ASSERT_EQ(from_pcd.size(), n);
  for (std::size_t i : {std::size_t{0}, n / 2, n - 1})  // PCL writes 8 digits
    EXPECT_LT((from_pcd.points[i] - cloud.points[i]).norm(), 1e-4f) << i;

  const std::string ply = test::readText(dir / "big.ply");
  const std::size_t header_lines = 9;                               // ply, format, element, 5 properties, end_header
  auto lineStart = [](const std::string& text, std::size_t line) {  // 1-based
    std::size_t pos = 0;
    for (std::size_t l = 1; l < line; ++l) pos = text.find('\n', pos) + 1;
    return pos;
  };
  // A bad value in a late vertex, and an earlier one that must be named instead.
  std::string bad = ply;
  const std::size_t late = lineStart(bad, header_lines + 140001);
  bad.replace(late, 1, "x");
  writeText(dir / "bad.ply", bad);
  expectInputError([&] { readScan(dir / "bad.ply"); },
                   {"bad.ply:" + std::to_string(header_lines + 140001) + ":", "vertex 140000"});
  bad.replace(lineStart(bad, header_lines + 70001), 1, "y");
  writeText(dir / "bad.ply", bad);
  expectInputError([&] { readScan(dir / "bad.ply"); },
                   {"bad.ply:" + std::to_string(header_lines + 70001) + ":", "vertex 70000"});
  // Fewer lines than vertices: truncated at the first missing one.
  writeText(dir / "short.ply", ply.substr(0, lineStart(ply, header_lines + 149001)));
  expectInputError([&] { readScan(dir / "short.ply"); }, {"short.ply", "data ends at vertex 149000"});
  // A PCD with a row more than POINTS names that row's line.
  std::string pcd = test::readText(dir / "ascii.pcd");
  const std::size_t pcd_header = 11;
  pcd.insert(lineStart(pcd, pcd_header + 100001), "1 2 3 4\n");
  writeText(dir / "extra.pcd", pcd);
  expectInputError([&] { readScan(dir / "extra.pcd"); },
                   {"extra.pcd:" + std::to_string(pcd_header + n + 1) + ":", "more rows"});
}

TEST(ScanIo, LineChunksStartAtLineStartsAndCountEveryLine) {
  std::string text;
  for (int i = 0; i < 400000; ++i) text += std::to_string(i) + (i % 3 ? " 1.5 -2\n" : "\r\n");
  text += "last line without a newline";
  const auto chunks = scan_parsing::lineChunks(text.data(), text.data() + text.size());
  if (tbb::this_task_arena::max_concurrency() < 2) {  // one core: one piece
    EXPECT_EQ(chunks.size(), 1u);
    return;
  }
  ASSERT_GT(chunks.size(), 2u);
  const char* expected_begin = text.data();
  std::size_t lines = 0;
  for (const auto& c : chunks) {
    EXPECT_EQ(c.begin, expected_begin);
    EXPECT_TRUE(c.begin == text.data() || c.begin[-1] == '\n');
    EXPECT_EQ(c.first_line, lines);
    EXPECT_EQ(c.lines, static_cast<std::size_t>(std::count(c.begin, c.end, '\n')));
    lines += c.lines;
    expected_begin = c.end;
  }
  EXPECT_EQ(expected_begin, text.data() + text.size());
  EXPECT_EQ(lines, 400000u);
  EXPECT_EQ(scan_parsing::lineChunks(text.data(), text.data() + 1000).size(), 1u);  // small: one piece
}

// Plain decimals take a fast path of our own; every token must read as the correctly
// rounded double, strtod's, as the library's path reads it. Tokens are read one after
// another from one buffer (eight bytes at a time) and alone (the last bytes of a buffer).
TEST(ScanIo, NumberTokensReadAsStrtodReadsThem) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> digit(0, 9), length(1, 18), sign(0, 3), form(0, 9);
  std::vector<std::string> tokens;
  std::string buffer;
  while (tokens.size() < 200000) {
    std::string token = sign(rng) == 0 ? "-" : "";
    const int digits = length(rng);
    std::string number;
    for (int d = 0; d < digits; ++d) number += static_cast<char>('0' + digit(rng));
    const int kind = form(rng);
    if (kind < 6) number.insert(static_cast<std::size_t>(digit(rng)) % (number.size() + 1), ".");
    if (kind == 6) number += "e-" + std::to_string(digit(rng));
    token += number;
    if (token == "." || token == "-.") continue;
    const char separator = kind == 7 ? '\t' : kind == 8 ? '\n' : ' ';
    tokens.push_back(token);
    buffer += token + separator;
    const std::string line = token + separator;
    const char* p = line.data();
    double value = 0;
    ASSERT_TRUE(scan_parsing::parseNumberToken(p, line.data() + line.size(), value)) << token;
    EXPECT_EQ(p, line.data() + token.size()) << token;
    EXPECT_EQ(value, std::strtod(token.c_str(), nullptr)) << token;
  }
  const char* p = buffer.data();
  for (const std::string& token : tokens) {
    const char* token_begin = p;
    double value = 0;
    ASSERT_TRUE(scan_parsing::parseNumberToken(p, buffer.data() + buffer.size(), value)) << token;
    ASSERT_EQ(std::string(token_begin, p), token);
    EXPECT_EQ(value, std::strtod(token.c_str(), nullptr)) << token;
    ++p;
  }
}

// A line read at once, by each line reader (skipped where it is not built or the CPU
// lacks it), must give what reading it token by token (fast_float) gives, and refuse
// (p unmoved) every line that is not `values` plain decimals separated by single spaces.
class PlainDecimalLines : public ::testing::TestWithParam<scan_parsing::LineReader> {};

TEST_P(PlainDecimalLines, ReadAsTheirTokens) {
  const scan_parsing::LineReader reader = GetParam();
  if (!scan_parsing::lineReaderAvailable(reader)) GTEST_SKIP() << "this line reader is not built or not on this CPU";
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> digit(0, 9), length(1, 16), count(1, 9), odd(0, 39);
  const std::string padding(96, '7');  // the reader loads bytes before and past the line
  std::size_t plain = 0;
  for (int i = 0; i < 50000; ++i) {
    const int values = count(rng);
    std::string line;
    bool is_plain = true;
    for (int k = 0; k < values; ++k) {
      if (k) line += ' ';
      std::string token = digit(rng) < 3 ? "-" : "";
      const int digits = length(rng);
      for (int d = 0; d < digits; ++d) token += static_cast<char>('0' + digit(rng));
      if (digit(rng) < 8) token.insert(token.size() - static_cast<std::size_t>(digit(rng)) % (digits + 1), ".");
      is_plain = is_plain && digits <= 15;
      line += token;
    }
    // Now and then something the line reader must leave to the token reader, or (a
    // space, a minus) something that may or may not keep the line plain.
    static const char* const kOdd[] = {"  ", "\t", "e-5", "+", "..", "\r", "x", " ", "-"};
    const int oddity = odd(rng);
    if (oddity < 9) line.insert(static_cast<std::size_t>(digit(rng)) % (line.size() + 1), kOdd[oddity]);
    const int asked = odd(rng) == 0 ? values + 1 : values;
    const std::string text = padding + line + "\n" + padding;
    const char* const line_begin = text.data() + padding.size();
    const char* p = line_begin;
    std::vector<float> row(static_cast<std::size_t>(asked));
    const bool read =
        scan_parsing::parsePlainDecimalLine(reader, text.data(), p, text.data() + text.size(), row.size(), row.data());
    if (oddity >= 9 && asked == values && is_plain && line.size() < 64) {
      EXPECT_TRUE(read) << line;
      ++plain;
    }
    if (oddity < 7 || (oddity >= 9 && asked != values)) {
      EXPECT_FALSE(read) << line;
    }
    if (!read) {
      EXPECT_EQ(p, line_begin) << line;
      continue;
    }
    EXPECT_EQ(p, line_begin + line.size() + 1) << line;
    const char* q = line.data();
    for (std::size_t k = 0; k < row.size(); ++k) {
      while (*q == ' ') ++q;
      float value = 0;
      ASSERT_TRUE(scan_parsing::parseNumberToken(q, line.data() + line.size(), value)) << line;
      EXPECT_EQ(std::memcmp(&value, &row[k], sizeof value), 0) << line << " value " << k;
    }
    EXPECT_EQ(q, line.data() + line.size()) << line;
  }
  EXPECT_GT(plain, 10000u);  // the line reader was tried on many lines it must take
}

INSTANTIATE_TEST_SUITE_P(ScanIo, PlainDecimalLines,
                         ::testing::Values(scan_parsing::LineReader::kSse2, scan_parsing::LineReader::kAvx2,
                                           scan_parsing::LineReader::kAvx512),
                         [](const ::testing::TestParamInfo<scan_parsing::LineReader>& info) {
                           switch (info.param) {
                             case scan_parsing::LineReader::kSse2:
                               return std::string("Sse2");
                             case scan_parsing::LineReader::kAvx2:
                               return std::string("Avx2");
                             case scan_parsing::LineReader::kAvx512:
                               return std::string("Avx512");
                           }
                           return std::string();
                         });

// The line reader loads up to 15 bytes before a line: it takes a line with 15 readable
// bytes before it (a sanitizer build checks that it reads none before), not one with 14.
TEST(ScanIo, PlainDecimalLineReadsOnlyWhatItMay) {
  if (!scan_parsing::lineReaderAvailable(scan_parsing::LineReader::kSse2))
    GTEST_SKIP() << "built without the line readers";
  const std::string line = "1.5 -2.25 3\n";
  for (const std::size_t before : {15u, 14u}) {
    std::vector<char> buffer(before + line.size() + 64, ' ');
    std::copy(line.begin(), line.end(), buffer.begin() + static_cast<std::ptrdiff_t>(before));
    const char* p = buffer.data() + before;
    float row[3] = {0, 0, 0};
    const bool read = scan_parsing::parsePlainDecimalLine(buffer.data(), p, buffer.data() + buffer.size(), 3, row);
    EXPECT_EQ(read, before == 15u) << before;
    if (read) {
      EXPECT_EQ(row[0], 1.5f);
      EXPECT_EQ(row[1], -2.25f);
      EXPECT_EQ(row[2], 3.0f);
    }
  }
}

TEST(ScanIo, PlyTruncatedAscii) {
  const fs::path f = test::scratchDir() / "t.ply";
  writeText(f,
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n1 2 3\n4 5 6\n");
  expectInputError([&] { readScan(f); }, {f.string(), "truncated", "3 vertices"});
}

TEST(ScanIo, PlyMalformedValueNamesLine) {
  const fs::path f = test::scratchDir() / "m.ply";
  writeText(f,
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n1 2 3\n4 abc 6\n");
  expectInputError([&] { readScan(f); }, {f.string() + ":9:"});
}

TEST(ScanIo, PlyWrongArityNamesLine) {
  const fs::path f = test::scratchDir() / "w.ply";
  writeText(f,
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n1 2 3 4\n4 5 6\n");
  expectInputError([&] { readScan(f); }, {f.string() + ":8:", "more than 3 values"});
}

TEST(ScanIo, PlyTruncatedBinary) {
  const fs::path dir = test::scratchDir();
  writePly(dir / "b.ply", makeCloud(10, false), PlyFormat::BinaryLittleEndian);
  std::string data = test::readText(dir / "b.ply");
  data.resize(data.size() - 5);
  writeText(dir / "c.ply", data);
  expectInputError([&] { readScan(dir / "c.ply"); }, {"c.ply", "truncated", "10 vertices"});
}

TEST(ScanIo, PlyHeaderErrors) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "a.ply", "PLX\n");
  expectInputError([&] { readScan(dir / "a.ply"); }, {"a.ply", "not a PLY"});
  writeText(dir / "b.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n");
  expectInputError([&] { readScan(dir / "b.ply"); }, {"b.ply", "end_header"});
  writeText(dir / "c.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
  expectInputError([&] { readScan(dir / "c.ply"); }, {"c.ply", "x, y or z"});
}

TEST(ScanIo, PlyBigEndianAndDoubles) {
  const fs::path f = test::scratchDir() / "be.ply";
  std::string s =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
      "property double z\nproperty uchar intensity\nend_header\n";
  for (double v : {1.5, -2.0, 3.25}) {
    char b[8];
    std::memcpy(b, &v, 8);
    std::reverse(b, b + 8);
    s.append(b, 8);
  }
  s.push_back(static_cast<char>(200));
  writeText(f, s);
  const PointCloud c = readScan(f);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.points[0], Eigen::Vector3f(1.5f, -2.0f, 3.25f));
  EXPECT_EQ(c.intensity[0], 200.0f);
}

// float32 little endian (the fast path), fields in another order and one of another
// type between them, a non-finite point dropped.
TEST(ScanIo, PlyFloat32FieldsInAnyOrder) {
  const fs::path f = test::scratchDir() / "le.ply";
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float time\nproperty float z\n"
      "property uchar ring\nproperty float y\nproperty float x\nproperty float intensity\nend_header\n";
  auto vertex = [&](float time, float z, unsigned char ring, float y, float x, float intensity) {
    for (float v : {time, z}) s.append(reinterpret_cast<const char*>(&v), 4);
    s.push_back(static_cast<char>(ring));
    for (float v : {y, x, intensity}) s.append(reinterpret_cast<const char*>(&v), 4);
  };
  vertex(-0.05f, 3.0f, 7, 2.0f, 1.0f, 0.5f);
  vertex(-0.04f, std::nanf(""), 8, 0.0f, 0.0f, 0.0f);
  vertex(-0.03f, 6.0f, 9, 5.0f, 4.0f, 0.25f);
  writeText(f, s);
  ScanReadStats stats;
  const PointCloud c = readScan(f, &stats);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(stats.dropped_nonfinite, 1u);
  EXPECT_EQ(c.points[0], Eigen::Vector3f(1.0f, 2.0f, 3.0f));
  EXPECT_EQ(c.points[1], Eigen::Vector3f(4.0f, 5.0f, 6.0f));
  EXPECT_EQ(c.intensity, (std::vector<float>{0.5f, 0.25f}));
  EXPECT_EQ(c.time, (std::vector<float>{-0.05f, -0.03f}));
}

// ------------------------------------------------------------------ NaN, empty
TEST(ScanIo, NonFinitePointsAreDroppedAndCounted) {
  const fs::path f = test::scratchDir() / "n.ply";
  writeText(f,
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n1 2 3\nnan 0 0\n4 inf 6\n7 8 9\n");
  ScanReadStats stats;
  const PointCloud c = readScan(f, &stats);
  EXPECT_EQ(c.size(), 2u);
  EXPECT_EQ(stats.dropped_nonfinite, 2u);
}

// ASCII rows are appended to the cloud a batch at a time: points dropped anywhere, a
// batch boundary included, leave every other point with its own intensity and time.
TEST(ScanIo, NonFinitePointsAreDroppedAcrossRowBatches) {
  const fs::path dir = test::scratchDir();
  const std::size_t n = 1000;
  std::string ply = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(n) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
                    "property float time\nend_header\n";
  std::string pcd = pcdHeader("ascii", n);
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < n; ++i) {
    const bool dropped = i % 7 == 3 || (i >= 250 && i < 262);
    const std::string x = dropped ? (i % 2 ? "nan" : "-inf") : std::to_string(i);
    const std::string point =
        x + " " + std::to_string(i) + ".5 -" + std::to_string(i) + " " + (i % 11 == 0 ? "nan" : "0.25");
    ply += point + " " + std::to_string(static_cast<double>(i) / 1000) + "\n";
    pcd += point + "\n";
    if (!dropped) kept.push_back(i);
  }
  writeText(dir / "d.ply", ply);
  writeText(dir / "d.pcd", pcd);
  for (const char* name : {"d.ply", "d.pcd"}) {
    SCOPED_TRACE(name);
    ScanReadStats stats;
    const PointCloud cloud = readScan(dir / name, &stats);
    EXPECT_EQ(stats.dropped_nonfinite, n - kept.size());
    ASSERT_EQ(cloud.size(), kept.size());
    ASSERT_EQ(cloud.hasTime(), std::string(name) == "d.ply");
    for (std::size_t k = 0; k < kept.size(); ++k) {
      const auto i = static_cast<float>(kept[k]);
      ASSERT_EQ(cloud.points[k], Eigen::Vector3f(i, i + 0.5f, -i)) << k;
      EXPECT_EQ(cloud.intensity[k], kept[k] % 11 == 0 ? 0.0f : 0.25f) << k;
      if (cloud.hasTime()) {
        EXPECT_EQ(cloud.time[k], static_cast<float>(static_cast<double>(kept[k]) / 1000)) << k;
      }
    }
  }
}

// Every binary reader writes points in place: a point with a non-finite coordinate
// anywhere is dropped, and every other keeps its own intensity (0 where non-finite) and time.
TEST(ScanIo, NonFinitePointsAreDroppedByEveryBinaryReader) {
  const fs::path dir = test::scratchDir();
  PointCloud written = makeCloud(1000, true), expected;
  for (std::size_t i = 0; i < written.size(); ++i) {
    if (i % 7 == 3) written.points[i].x() = std::nanf("");
    if (i % 13 == 5) written.points[i].z() = -std::numeric_limits<float>::infinity();
    if (i % 11 == 0) written.intensity[i] = std::nanf("");
    if (!written.points[i].allFinite()) continue;
    expected.points.push_back(written.points[i]);
    expected.intensity.push_back(std::isfinite(written.intensity[i]) ? written.intensity[i] : 0.0f);
    expected.time.push_back(written.time[i]);
  }
  writePly(dir / "float32.ply", written, PlyFormat::BinaryLittleEndian);
  writePcd(dir / "float32.pcd", written);
  std::string doubles = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(written.size()) +
                        "\nproperty double x\nproperty double y\nproperty double z\nproperty double intensity\n"
                        "property double time\nend_header\n";
  std::string bin;
  pcl::PointCloud<pcl::PointXYZI> pcl_cloud;
  for (std::size_t i = 0; i < written.size(); ++i) {
    const Eigen::Vector3f& q = written.points[i];
    for (const double v :
         {double{q.x()}, double{q.y()}, double{q.z()}, double{written.intensity[i]}, double{written.time[i]}})
      doubles.append(reinterpret_cast<const char*>(&v), sizeof v);
    const float kitti[4] = {q.x(), q.y(), q.z(), written.intensity[i]};
    bin.append(reinterpret_cast<const char*>(kitti), sizeof kitti);
    pcl::PointXYZI point;
    point.x = q.x(), point.y = q.y(), point.z = q.z(), point.intensity = written.intensity[i];
    pcl_cloud.push_back(point);
  }
  writeText(dir / "doubles.ply", doubles);
  writeText(dir / "kitti.bin", bin);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed((dir / "compressed.pcd").string(), pcl_cloud), 0);
  for (const char* name : {"float32.ply", "float32.pcd", "doubles.ply", "kitti.bin", "compressed.pcd"}) {
    SCOPED_TRACE(name);
    ScanReadStats stats;
    const PointCloud cloud = readScan(dir / name, &stats);
    EXPECT_EQ(stats.dropped_nonfinite, written.size() - expected.size());
    ASSERT_EQ(cloud.size(), expected.size());
    const bool with_time = cloud.hasTime();
    EXPECT_EQ(with_time, std::string(name).find("ply") != std::string::npos || std::string(name) == "float32.pcd");
    for (std::size_t k = 0; k < cloud.size(); ++k) {
      ASSERT_EQ(cloud.points[k], expected.points[k]) << k;
      ASSERT_EQ(cloud.intensity[k], expected.intensity[k]) << k;
      if (with_time) {
        ASSERT_EQ(cloud.time[k], expected.time[k]) << k;
      }
    }
  }
}

TEST(ScanIo, EmptyScansAreErrors) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "e.ply",
            "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n");
  expectInputError([&] { readScan(dir / "e.ply"); }, {"e.ply", "empty scan"});
  writeText(dir / "n.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nend_header\nnan nan nan\n");
  expectInputError([&] { readScan(dir / "n.ply"); }, {"n.ply", "NaN"});
  writeText(dir / "e.bin", "");
  expectInputError([&] { readScan(dir / "e.bin"); }, {"e.bin", "empty scan"});
  expectInputError([&] { readScan(dir / "missing.pcd"); }, {"missing.pcd", "not found"});
  writeText(dir / "x.xyz", "1 2 3\n");
  expectInputError([&] { readScan(dir / "x.xyz"); }, {"x.xyz", "unknown scan format"});
}

// ------------------------------------------------------------------ KITTI .bin
TEST(ScanIo, KittiBin) {
  const fs::path dir = test::scratchDir();
  const float values[8] = {1, 2, 3, 0.5f, -1, -2, -3, 0.25f};
  writeText(dir / "a.bin", std::string(reinterpret_cast<const char*>(values), sizeof values));
  const PointCloud c = readScan(dir / "a.bin");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(-1, -2, -3));
  EXPECT_EQ(c.intensity[0], 0.5f);
  writeText(dir / "b.bin", std::string(reinterpret_cast<const char*>(values), sizeof values - 4));
  expectInputError([&] { readScan(dir / "b.bin"); }, {"b.bin", "multiple of 16"});
}

// ------------------------------------------------------------------ PCD
TEST(ScanIo, PcdAsciiBinaryAndCompressed) {
  const fs::path dir = test::scratchDir();
  pcl::PointCloud<pcl::PointXYZI> pc;
  for (int i = 0; i < 40; ++i) {
    pcl::PointXYZI p;
    p.x = i * 0.5f;
    p.y = -i * 0.25f;
    p.z = 2.0f;
    p.intensity = i;
    pc.push_back(p);
  }
  pcl::io::savePCDFileASCII((dir / "a.pcd").string(), pc);
  pcl::io::savePCDFileBinary((dir / "b.pcd").string(), pc);
  pcl::io::savePCDFileBinaryCompressed((dir / "c.pcd").string(), pc);
  for (const char* name : {"a.pcd", "b.pcd", "c.pcd"}) {
    const PointCloud c = readScan(dir / name);
    ASSERT_EQ(c.size(), 40u) << name;
    EXPECT_NEAR(c.points[7].x(), 3.5f, 1e-6) << name;
    EXPECT_NEAR(c.points[7].y(), -1.75f, 1e-6) << name;
    EXPECT_EQ(c.intensity[7], 7.0f) << name;
  }
}

TEST(ScanIo, PcdHeaderDisagreesWithData) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "rows.pcd", pcdHeader("ascii", 3) + "1 2 3 4\n5 6 7 8\n");
  expectInputError([&] { readScan(dir / "rows.pcd"); }, {"rows.pcd", "POINTS 3", "2 rows"});
  writeText(dir / "arity.pcd", pcdHeader("ascii", 2) + "1 2 3 4\n5 6 7\n");
  expectInputError([&] { readScan(dir / "arity.pcd"); }, {"arity.pcd:13:", "expected 4 values, got 3"});
  const float data[4] = {1, 2, 3, 4};
  writeText(dir / "bin.pcd", pcdHeader("binary", 2) + std::string(reinterpret_cast<const char*>(data), 16));
  expectInputError([&] { readScan(dir / "bin.pcd"); }, {"bin.pcd", "truncated", "2 points"});
  writeText(dir / "wh.pcd",
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\nPOINTS 2\nDATA ascii\n"
            "1 2 3\n4 5 6\n");
  expectInputError([&] { readScan(dir / "wh.pcd"); }, {"wh.pcd", "WIDTH x HEIGHT"});
  writeText(dir / "fields.pcd",
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expectInputError([&] { readScan(dir / "fields.pcd"); }, {"fields.pcd", "3 FIELDS but 2 SIZE"});
  writeText(dir / "nodata.pcd", "VERSION 0.7\nFIELDS x y z\n");
  expectInputError([&] { readScan(dir / "nodata.pcd"); }, {"nodata.pcd"});
}

// ------------------------------------------------------------------ pose files
TEST(PosesIo, WrongArityNamesFileAndLine) {
  const fs::path dir = test::scratchDir();
  writeText(dir / "p.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n\n1 0 0 0 0 1 0 0 0 0 1\n");
  expectInputError([&] { readKittiPoses(dir / "p.txt"); }, {"p.txt:3:", "expected 12 numbers", "got 11"});
  writeText(dir / "t.txt", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n");
  expectInputError([&] { readTumPoses(dir / "t.txt"); }, {"t.txt:2:", "expected 8 numbers"});
  writeText(dir / "a.txt", "17.6\n1 2 3 4 5\n");
  expectInputError([&] { readCarlaActorTransform(dir / "a.txt"); }, {"a.txt:2:", "x y z roll pitch yaw"});
  expectInputError([&] { readKittiPoses(dir / "none.txt"); }, {"none.txt", "not found"});
}

TEST(PosesIo, KittiAndTumRoundTrip) {
  const fs::path dir = test::scratchDir();
  std::vector<Pose> poses;
  std::vector<StampedPose> stamped;
  for (int i = 0; i < 5; ++i) {
    poses.push_back(makePose({i * 1.0, i * 0.5, 0.1}, RollPitchYaw{0.01 * i, -0.02 * i, 0.3 * i}));
    stamped.push_back({10.0 + i * 0.1, poses.back()});
  }
  writeKittiPoses(dir / "k.txt", poses);
  writeTumPoses(dir / "t.txt", stamped);
  EXPECT_EQ(detectTrajectoryFormat(dir / "k.txt"), TrajectoryFormat::Kitti);
  EXPECT_EQ(detectTrajectoryFormat(dir / "t.txt"), TrajectoryFormat::Tum);
  const auto k = readKittiPoses(dir / "k.txt");
  const auto t = readTumPoses(dir / "t.txt");
  ASSERT_EQ(k.size(), 5u);
  ASSERT_EQ(t.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_TRUE(k[i].isApprox(poses[i], 1e-7));
    EXPECT_TRUE(t[i].pose.isApprox(poses[i], 1e-7));
    EXPECT_NEAR(t[i].timestamp, stamped[i].timestamp, 1e-9);
  }
}

TEST(ThesisPairs, RoundTripAndErrors) {
  const fs::path dir = test::scratchDir();
  ThesisPairResult r;
  r.source_id = 263;
  r.target_id = 264;
  r.fitness = 0.0113848;
  r.transform.topLeftCorner<3, 3>() = rotationFromRPY({0.01, -0.02, 0.0377});
  r.transform.topRightCorner<3, 1>() = Eigen::Vector3d(0.1, -0.2, 0.3);
  writeThesisPair(dir, r);
  const auto all = readThesisPairFolder(dir);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].source_id, 263);
  EXPECT_EQ(all[0].target_id, 264);
  EXPECT_NEAR(all[0].fitness, r.fitness, 1e-12);
  EXPECT_TRUE(all[0].transform.isApprox(r.transform, 1e-8));
  writeText(dir / "000001-000002.txt", "0.1\n1 0 0 0\n0 1 0 0\n");
  expectInputError([&] { readThesisPairFolder(dir); }, {"000001-000002.txt", "expected 6 lines"});
  // A bad value is named with the file's own line number, blank lines counted.
  writeText(dir / "000001-000002.txt", "0.1\n\n1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n0 0 0\n");
  expectInputError([&] { readThesisPairFolder(dir); }, {"000001-000002.txt:5:", "not a number: 'x'"});
  writeText(dir / "000001-000002.txt", "0.1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n0 0 nan\n");
  expectInputError([&] { readThesisPairFolder(dir); }, {"000001-000002.txt:6:", "non-finite value: 'nan'"});
}

// ------------------------------------------------------------------ layouts
TEST(Layouts, CarlaGroundTruthIsVehicleTimesMountAndScansAreMirrored) {
  const fs::path dir = test::scratchDir() / "rec";
  fs::create_directories(dir / "pointclouds");
  PointCloud cloud = makeCloud(5, false);
  writePly(dir / "pointclouds" / "000015.ply", cloud, PlyFormat::Ascii);
  writePly(dir / "pointclouds" / "000030.ply", cloud, PlyFormat::Ascii);
  const CarlaTransform mount{0.5, 0.0, 2.0, 0, 0, 0};
  writeCarlaRelativeTransform(dir / "relative_transform.txt", mount);
  fs::create_directories(dir / "actortransforms");
  const CarlaTransform v15{10, 5, 0.5, 1, 2, 30}, v30{12, 6, 0.6, 0, -1, 35};
  writeCarlaActorTransform(dir / "actortransforms" / "000015.txt", {1.5, v15});
  writeCarlaActorTransform(dir / "actortransforms" / "000030.txt", {3.0, v30});

  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.layout(), Layout::Carla);
  ASSERT_EQ(rec.size(), 2u);
  EXPECT_EQ(rec.info(0).id, 15);
  EXPECT_EQ(rec.info(1).id, 30);  // gaps in frame numbers are kept
  EXPECT_DOUBLE_EQ(rec.info(1).timestamp, 3.0);
  EXPECT_TRUE(rec.info(0).ground_truth->isApprox(poseFromCarla(v15) * poseFromCarla(mount), 1e-9));
  const Frame f = rec.load(0);
  EXPECT_EQ(f.cloud.points[3].y(), -cloud.points[3].y());
  EXPECT_EQ(f.cloud.points[3].x(), cloud.points[3].x());

  fs::remove(dir / "actortransforms" / "000030.txt");
  expectInputError([&] { Recording::open(dir); }, {"000030.txt", "missing actor transform for frame 30"});
  fs::remove(dir / "relative_transform.txt");
  expectInputError([&] { Recording::open(dir); }, {"relative_transform.txt", "missing"});
}

TEST(Layouts, KittiOdometryPosesInLidarFrame) {
  const fs::path dir = test::scratchDir() / "sequences" / "04";
  fs::create_directories(dir / "velodyne");
  const float pt[4] = {1, 2, 3, 0.5f};
  for (const char* n : {"000000.bin", "000001.bin"})
    writeText(dir / "velodyne" / n, std::string(reinterpret_cast<const char*>(pt), 16));
  writeText(dir / "calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27\n");
  writeText(dir / "times.txt", "0.0\n0.1\n");
  const Pose p1 = makePose({0.1, 0.2, 1.0}, RollPitchYaw{0, 0.05, 0});
  fs::create_directories(dir.parent_path().parent_path() / "poses");
  writeText(dir.parent_path().parent_path() / "poses" / "04.txt",
            toKittiLine(Pose::Identity()) + "\n" + toKittiLine(p1) + "\n");
  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.layout(), Layout::KittiOdometry);
  ASSERT_TRUE(rec.hasGroundTruth());
  const Pose tr = parseKittiLine("0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27");
  EXPECT_TRUE(rec.info(1).ground_truth->isApprox(tr.inverse() * p1 * tr, 1e-9));
  EXPECT_TRUE(rec.info(0).ground_truth->isApprox(Pose::Identity(), 1e-9));
  // Camera z forward becomes LIDAR x forward.
  EXPECT_NEAR(rec.info(1).ground_truth->translation().x(), 1.0, 1e-2);
  writeText(dir / "times.txt", "0.0\n");
  expectInputError([&] { Recording::open(dir); }, {"times.txt", "1 times", "2 scans"});
}

TEST(Layouts, ScanFolderWithPosesThatDoNotMatch) {
  const fs::path dir = test::scratchDir();
  fs::create_directories(dir / "scans");
  for (const char* n : {"a.ply", "b.ply", "c.ply"}) writePly(dir / "scans" / n, makeCloud(3, false), PlyFormat::Ascii);
  writeText(dir / "poses.txt", toKittiLine(Pose::Identity()) + "\n" + toKittiLine(Pose::Identity()) + "\n");
  expectInputError([&] { Recording::open(dir); }, {"poses.txt", "2 poses", "3 scans"});
  writeText(dir / "poses.txt", "0.0 0 0 0 0 0 0 1\n0.1 1 0 0 0 0 0 1\n0.2 2 0 0 0 0 0 1\n");
  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.layout(), Layout::ScanFolder);
  EXPECT_DOUBLE_EQ(rec.info(2).timestamp, 0.2);
  EXPECT_NEAR(rec.info(2).ground_truth->translation().x(), 2.0, 1e-12);
  EXPECT_EQ(rec.info(1).id, 1);  // non-numeric names: ids are indices
}

TEST(Layouts, MissingAndUnknownFolders) {
  const fs::path dir = test::scratchDir();
  expectInputError([&] { Recording::open(dir / "nope"); }, {"nope", "not found"});
  expectInputError([&] { Recording::open(dir); }, {dir.string(), "no recording layout"});
}

TEST(Layouts, ManyFramesOpenWithoutLoadingScans) {
  const fs::path dir = test::scratchDir();
  const float pt[4] = {1, 2, 3, 0.5f};
  for (int i = 0; i < 1000; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.bin", i);
    writeText(dir / "scans" / name, std::string(reinterpret_cast<const char*>(pt), 16));
  }
  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.size(), 1000u);
  EXPECT_EQ(rec.load(999).cloud.size(), 1u);
  EXPECT_EQ(rec.info(999).id, 999);
}

TEST(ScanIo, AFileReadAfterALargerOneHoldsOnlyItsOwnBytes) {
  // Scans are read into a buffer that each thread keeps between files.
  const fs::path dir = test::scratchDir();
  writePly(dir / "large.ply", makeCloud(500, true), PlyFormat::Ascii);
  writePly(dir / "small.ply", makeCloud(3, false), PlyFormat::Ascii);
  const float pt[4] = {1, 2, 3, 0.5f};
  writeText(dir / "small.bin", std::string(reinterpret_cast<const char*>(pt), 16));
  EXPECT_EQ(readScan(dir / "large.ply").size(), 500u);
  expectSameCloud(readScan(dir / "small.ply"), makeCloud(3, false));
  EXPECT_EQ(readScan(dir / "large.ply").size(), 500u);
  EXPECT_EQ(readScan(dir / "small.bin").size(), 1u);
}

// ------------------------------------------------------------------ read-ahead

namespace {
// A folder of `count` scans; scan i has i + 1 points.
fs::path scanFolder(std::size_t count) {
  const fs::path dir = test::scratchDir();
  for (std::size_t i = 0; i < count; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.ply", i);
    fs::create_directories(dir / "scans");
    writePly(dir / "scans" / name, makeCloud(i + 1, true), PlyFormat::BinaryLittleEndian);
  }
  return dir;
}
}  // namespace

TEST(ScanReadAhead, HandsOutEveryFrameInOrderAsLoadWould) {
  const Recording rec = Recording::open(scanFolder(9));
  ScanReadAhead scans(rec, rec.size(), 2);
  for (std::size_t i = 0; i < rec.size(); ++i) {
    const Frame frame = scans.next();
    EXPECT_EQ(frame.info.id, rec.info(i).id);
    expectSameCloud(frame.cloud, rec.load(i).cloud);
  }
  EXPECT_THROW(scans.next(), Error);
  ScanReadAhead chosen(rec, {4, 1, 7}, 1);
  for (std::size_t i : {4, 1, 7}) EXPECT_EQ(chosen.next().info.id, rec.info(i).id);
}

TEST(ScanReadAhead, AnUnreadableScanFailsAfterTheFramesBeforeIt) {
  const fs::path dir = scanFolder(6);
  writeText(dir / "scans" / "000003.ply", "ply\nformat ascii 1.0\nelement vertex 2\n");
  const Recording rec = Recording::open(dir);
  ScanReadAhead scans(rec, rec.size(), 4);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(scans.next().cloud.size(), i + 1);
  expectInputError([&] { scans.next(); }, {"000003.ply", "end_header"});
}

TEST(ScanReadAhead, StopsWhenDroppedBeforeTheEnd) {
  const Recording rec = Recording::open(scanFolder(40));
  for (std::size_t taken = 0; taken < 3; ++taken) {
    ScanReadAhead scans(rec, rec.size(), 1);
    for (std::size_t i = 0; i < taken; ++i) EXPECT_EQ(scans.next().cloud.size(), i + 1);
  }  // each destructor returns with frames left unread
}

// ------------------------------------------------------------------ shared real data
TEST(RecordingShared, MulranScanFolder) {
  LIDARLOC_REQUIRE_SHARED(dir, "mulran-kaist03");
  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.layout(), Layout::ScanFolder);
  ASSERT_EQ(rec.size(), 21u);
  EXPECT_TRUE(rec.hasGroundTruth());
  EXPECT_NEAR(rec.info(1).timestamp - rec.info(0).timestamp, 6.0, 0.1);
  EXPECT_NEAR(rec.info(1).ground_truth->translation().x(), -0.830723, 1e-6);
  const Frame f = rec.load(0);
  EXPECT_GT(f.cloud.size(), 30000u);
}

TEST(RecordingShared, KittiRawDrive) {
  LIDARLOC_REQUIRE_SHARED(dir, "kitti-raw-drive");
  const Recording rec = Recording::open(dir);
  ASSERT_EQ(rec.size(), 22u);
  EXPECT_FALSE(rec.hasGroundTruth());
  const Frame f = rec.load(0);
  EXPECT_EQ(f.cloud.size(), 119978u);  // POINTS from the header, trailing bytes ignored
}

TEST(RecordingShared, ThesisCarlaPosesOnly) {
  LIDARLOC_REQUIRE_SHARED(dir, "thesis-carla");
  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.layout(), Layout::Carla);
  ASSERT_EQ(rec.size(), 100u);
  EXPECT_EQ(rec.info(0).id, 263);
  const Pose& p = *rec.info(0).ground_truth;
  // CARLA (-1.7624, 9.5599, 0.0106) yaw 90, lidar 4 m above: mirrored y, z + 4 (the
  // vehicle's 0.02 degree pitch moves the mount by 1.4 mm).
  EXPECT_NEAR(p.translation().x(), -1.7624155282974243, 2e-3);
  EXPECT_NEAR(p.translation().y(), -9.559887886047363, 2e-3);
  EXPECT_NEAR(p.translation().z(), 4.010625038295984268, 1e-6);
  EXPECT_NEAR(rpyFromRotation(p.linear()).yaw, -M_PI / 2, 1e-5);
  EXPECT_THROW(rec.load(0), InputError);
}

namespace {

// ---------------------------------------------------------------- hostile files
// Crafted headers end in an InputError naming the file, before anything sized by the
// header is allocated (these files are a few hundred bytes; each would ask for
// gigabytes or read out of bounds if the header were trusted).
std::string pcdWith(const std::string& fields_lines, const std::string& counts_lines, const std::string& data) {
  return "VERSION 0.7\n" + fields_lines + counts_lines + "VIEWPOINT 0 0 0 1 0 0 0\nDATA " + data + "\n";
}

TEST(HostileInput, PcdHeaderCountsAreRangeAndOverflowChecked) {
  const fs::path dir = test::scratchDir();
  const std::string xyz = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  const std::string tail = std::string(64, '\0');
  struct Case {
    std::string name, text, expected;
  };
  const std::vector<Case> cases = {
      {"huge_points", pcdWith(xyz, "WIDTH 1099511627776\nHEIGHT 1\nPOINTS 1099511627776\n", "binary") + tail,
       "truncated"},
      {"overflow", pcdWith(xyz, "WIDTH 4294967296\nHEIGHT 8589934592\n", "binary") + tail, "overflows"},
      {"points_beyond_64_bit", pcdWith(xyz, "WIDTH 1\nPOINTS 99999999999999999999999\n", "binary"), "out of range"},
      {"negative", pcdWith(xyz, "WIDTH -3\nPOINTS 3\n", "binary"), "not a non-negative integer"},
      {"size_zero", pcdWith("FIELDS x y z\nSIZE 4 0 4\nTYPE F F F\nCOUNT 1 1 1\n", "WIDTH 1\nPOINTS 1\n", "binary"),
       "SIZE 0 is not valid"},
      {"size_3", pcdWith("FIELDS x y z\nSIZE 4 3 4\nTYPE F U F\nCOUNT 1 1 1\n", "WIDTH 1\nPOINTS 1\n", "binary"),
       "SIZE 3 is not valid"},
      {"count_huge",
       pcdWith("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 4294967296 1\n", "WIDTH 1\nPOINTS 1\n", "binary"),
       "COUNT 4294967296 is outside"},
      {"count_zero", pcdWith("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 0 1\n", "WIDTH 1\nPOINTS 1\n", "binary"),
       "COUNT 0 is outside"},
      {"ascii_huge", pcdWith(xyz, "WIDTH 1099511627776\nPOINTS 1099511627776\n", "ascii") + "1 2 3\n",
       "POINTS 1099511627776 but the data has 1 rows"},
  };
  for (const Case& c : cases) {
    const fs::path file = dir / (c.name + ".pcd");
    writeText(file, c.text);
    expectInputError([&] { readScan(file); }, {file.string(), c.expected});
  }
}

TEST(HostileInput, PcdCompressedSizesAreCheckedBeforeDecompressing) {
  const fs::path dir = test::scratchDir();
  const std::string header =
      pcdWith("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n", "WIDTH 2\nPOINTS 2\n", "binary_compressed");
  auto sizes = [](std::uint32_t compressed, std::uint32_t uncompressed) {
    std::string s(8, '\0');
    std::memcpy(s.data(), &compressed, 4);
    std::memcpy(s.data() + 4, &uncompressed, 4);
    return s;
  };
  struct Case {
    std::string name, body, expected;
  };
  const std::vector<Case> cases = {
      {"beyond_file", sizes(4000000000u, 24), "truncated: compressed block of 4000000000 bytes"},
      {"wrong_uncompressed", sizes(4, 4000000000u) + "abcd", "does not match POINTS x point size = 24"},
      {"corrupt_lzf", sizes(4, 24) + std::string("\xff\xff\xff\xff", 4), "corrupt LZF data"},
      {"no_sizes", "abc", "no size words"},
  };
  for (const Case& c : cases) {
    const fs::path file = dir / (c.name + ".pcd");
    writeText(file, header + c.body);
    expectInputError([&] { readScan(file); }, {file.string(), c.expected});
  }
  // A header promising far more points than its few compressed bytes can hold.
  const fs::path ratio = dir / "ratio.pcd";
  writeText(ratio,
            pcdWith("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n", "WIDTH 100000000\n", "binary_compressed") +
                sizes(4, 1200000000u) + "abcd");
  expectInputError([&] { readScan(ratio); }, {ratio.string(), "cannot hold"});
}

TEST(HostileInput, TokensThatAreNotNumbersAreErrors) {
  const fs::path dir = test::scratchDir();
  const fs::path pcd = dir / "words.pcd";
  writeText(pcd, pcdHeader("ascii", 2) + "1 2 3 4\nabc def ghi jkl\n");
  expectInputError([&] { readScan(pcd); }, {"words.pcd:13:", "not a number"});
  const fs::path suffix = dir / "suffix.pcd";
  writeText(suffix, pcdHeader("ascii", 1) + "1 2 3x 4\n");
  expectInputError([&] { readScan(suffix); }, {"suffix.pcd:12:", "not a number"});
  const fs::path ply = dir / "words.ply";
  writeText(ply,
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n1 two 3\n");
  expectInputError([&] { readScan(ply); }, {"words.ply:8:", "not a number"});
  // What other writers spell, and what must still be read.
  const fs::path spelled = dir / "spelled.pcd";
  writeText(spelled, pcdHeader("ascii", 3) + "+1 -2 3e0 0\nnan nan nan 0\n1e50 0 0 0\n");
  ScanReadStats stats;
  const PointCloud cloud = readScan(spelled, &stats);
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(1, -2, 3));
  EXPECT_EQ(stats.dropped_nonfinite, 2u) << "NaN and a value beyond float's range are dropped";
}

TEST(HostileInput, PlyVertexCountsAreCheckedAgainstTheFileSize) {
  const fs::path dir = test::scratchDir();
  const std::string props = "property float x\nproperty float y\nproperty float z\nend_header\n";
  const fs::path binary = dir / "binary.ply";
  writeText(binary, "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n" + props + "abcd");
  expectInputError([&] { readScan(binary); }, {binary.string(), "truncated: header says 1000000000000 vertices"});
  const fs::path ascii = dir / "ascii.ply";
  writeText(ascii, "ply\nformat ascii 1.0\nelement vertex 1000000000000\n" + props + "1 2 3\n");
  expectInputError([&] { readScan(ascii); }, {ascii.string(), "truncated"});
  const fs::path huge = dir / "huge.ply";
  writeText(huge, "ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\n" + props);
  expectInputError([&] { readScan(huge); }, {"huge.ply:3:", "malformed element line"});
  const fs::path folder = dir / "folder.ply";
  fs::create_directories(folder);
  expectInputError([&] { readScan(folder); }, {folder.string(), "not a regular file"});
}

TEST(HostileInput, PosesThatWouldMakeMetricsInfiniteAndPairIdsOutOfRange) {
  const fs::path dir = test::scratchDir();
  const fs::path kitti = dir / "poses.txt";
  writeText(kitti, "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1e308 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { readKittiPoses(kitti); }, {"poses.txt:2:", "beyond 1e9 m"});
  const fs::path tum = dir / "poses_tum.txt";
  writeText(tum, "0 1e300 0 0 0 0 0 1\n");
  expectInputError([&] { readTumPoses(tum); }, {"poses_tum.txt:1:", "beyond 1e9 m"});
  const fs::path pair = dir / "123456789012345678901234-000002.txt";
  writeText(pair, "1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n0 0 0\n");
  expectInputError([&] { readThesisPair(pair); }, {pair.string(), "out of range"});
}

}  // namespace
