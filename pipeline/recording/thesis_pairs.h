#pragma once
// The thesis' per-pair ICP result files, "AAAAAA-BBBBBB.txt" for source scan A and
// target scan B: line 1 fitness score; lines 2-5 the 4x4 transformation, a row per
// line; line 6 Euler angles (Eigen's eulerAngles(0, 1, 2) of its rotation, radians).
// The transformation maps source points into the target frame: p_B = T * p_A, so for
// consecutive frames A = k, B = k + 1 it is T_{k+1,k} = inv(P_{k+1}) * P_k.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace lidarloc {

struct ThesisPairResult {
  std::int64_t source_id = 0;  // A
  std::int64_t target_id = 0;  // B
  double fitness = 0;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  Eigen::Vector3d euler = Eigen::Vector3d::Zero();
};

ThesisPairResult readThesisPair(const std::filesystem::path& path);
// All AAAAAA-BBBBBB.txt files of a folder, sorted by source id; throws InputError if
// there are none or a file is malformed.
std::vector<ThesisPairResult> readThesisPairFolder(const std::filesystem::path& folder);
// Writes DIR/AAAAAA-BBBBBB.txt in the thesis' format (Euler angles computed here).
void writeThesisPair(const std::filesystem::path& dir, const ThesisPairResult& result);

}  // namespace lidarloc
