#pragma once
// loops.csv of a `lidarloc slam` run folder: one row per loop candidate, whether its
// verification accepted it and why not. The one writer and the one reader, for slam,
// the figures and the viewer.
#include <array>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace lidarloc::results {

struct LoopRow {
  std::size_t query_frame = 0, match_frame = 0;  // rows of the run's frames.csv (frame_index)
  double travel = 0;                             // [m] along the odometry's path between them
  double odometry_gap = 0;                       // [m] between them by the odometry
  double descriptor_distance = 0;
  double inlier_ratio = 0, constraint = 0;
  double runner_up_inlier_ratio = -1;  // -1: no distinct runner-up
  bool accepted = false;
  std::string verdict;                      // "accepted" or why it was refused
  double x = 0, y = 0, z = 0, yaw_deg = 0;  // the query in the match's frame, as measured
};

inline constexpr std::array<const char*, 14> kLoopColumns = {"query_frame",
                                                             "match_frame",
                                                             "travel_m",
                                                             "odometry_gap_m",
                                                             "descriptor_distance",
                                                             "inlier_ratio",
                                                             "constraint",
                                                             "runner_up_inlier_ratio",
                                                             "accepted",
                                                             "verdict",
                                                             "x",
                                                             "y",
                                                             "z",
                                                             "yaw_deg"};

std::string formatLoopsCsv(const std::vector<LoopRow>& rows);

// Columns by name, in any order; query_frame, match_frame and accepted are required,
// the others keep LoopRow's defaults when absent. Throws InputError naming the file
// and line.
std::vector<LoopRow> readLoopsCsv(const std::filesystem::path& file);

}  // namespace lidarloc::results
