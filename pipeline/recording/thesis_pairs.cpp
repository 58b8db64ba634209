#include "pipeline/recording/thesis_pairs.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <regex>
#include <stdexcept>
#include <utility>
#include <string>

#include "pipeline/common/inputs.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/text_lines.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

const std::regex kPairName(R"((\d+)-(\d+)\.txt)");

}  // namespace

ThesisPairResult readThesisPair(const fs::path& path) {
  std::smatch m;
  const std::string name = path.filename().string();
  if (!std::regex_match(name, m, kPairName))
    throw InputError(path, "not a thesis pair result name (expected AAAAAA-BBBBBB.txt)");
  ThesisPairResult r;
  // Frame ids are at most 18 digits (they fit int64); longer ones are not frame numbers.
  if (m[1].length() > 18 || m[2].length() > 18)
    throw InputError(path, "frame ids in the name are out of range (at most 18 digits)");
  r.source_id = std::stoll(m[1]);
  r.target_id = std::stoll(m[2]);
  std::vector<std::pair<std::string, std::size_t>> lines;  // each data line and its number
  forEachDataLine(path, kSmallTextBytes, "thesis pair file",
                  [&](const std::string& line, std::size_t number) { lines.emplace_back(line, number); });
  if (lines.size() != 6)
    throw InputError(path,
                     "expected 6 lines (fitness, 4 matrix rows, Euler angles), got " + std::to_string(lines.size()));
  auto numbers = [&](std::size_t i, std::size_t expected, const char* what) {
    try {
      return parseNumbers(lines[i].first, expected, what);
    } catch (const std::invalid_argument& e) {
      throw InputError(path, lines[i].second, e.what());
    }
  };
  r.fitness = numbers(0, 1, "the fitness")[0];
  for (int row = 0; row < 4; ++row) {
    const std::vector<double> v = numbers(static_cast<std::size_t>(row) + 1, 4, "a row of the transformation");
    for (int c = 0; c < 4; ++c) r.transform(row, c) = v[c];
  }
  const std::vector<double> e = numbers(5, 3, "Euler angles");
  r.euler = Eigen::Vector3d(e[0], e[1], e[2]);
  if (!(r.transform.topRightCorner<3, 1>().array().abs() <= 1e6).all())
    throw InputError(path, "translation beyond 1e6 m between two scans: not a registration result");
  return r;
}

std::vector<ThesisPairResult> readThesisPairFolder(const fs::path& folder) {
  if (!fs::is_directory(folder)) throw InputError(folder, "not a folder of thesis pair results");
  std::vector<ThesisPairResult> results;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && std::regex_match(name, kPairName)) results.push_back(readThesisPair(entry.path()));
  }
  if (results.empty()) throw InputError(folder, "no AAAAAA-BBBBBB.txt pair results");
  std::sort(results.begin(), results.end(),
            [](const ThesisPairResult& a, const ThesisPairResult& b) { return a.source_id < b.source_id; });
  return results;
}

void writeThesisPair(const fs::path& dir, const ThesisPairResult& r) {
  char name[64];
  std::snprintf(name, sizeof name, "%06lld-%06lld.txt", static_cast<long long>(r.source_id),
                static_cast<long long>(r.target_id));
  const Eigen::Matrix3d rot = r.transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d euler = rot.eulerAngles(0, 1, 2);
  std::string text;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.9g\n", r.fitness);
  text += buf;
  for (int row = 0; row < 4; ++row) {
    std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g\n", r.transform(row, 0), r.transform(row, 1),
                  r.transform(row, 2), r.transform(row, 3));
    text += buf;
  }
  std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", euler.x(), euler.y(), euler.z());
  text += buf;
  writeFileAtomically(dir / name, text);
}

}  // namespace lidarloc
