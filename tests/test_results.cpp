// The run folder's tables (pipeline/results), frames.csv and slam's loops.csv: what
// is written reads back exactly, and every way a row can be wrong names the file and
// line.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "pipeline/common/error.h"
#include "pipeline/results/frames_csv.h"
#include "pipeline/results/loops_csv.h"
#include "tests/test_support.h"

namespace lidarloc::results {
namespace {
namespace fs = std::filesystem;

TEST(FramesCsv, WhatIsWrittenReadsBack) {
  const std::vector<FrameRow> rows = {
      {0, 40, 0.5, 0, 0, 0, true, 1200, 0, 0.25, "", false, ""},
      {1, 41, 0.6, 0.0123, 0.875, 7, false, 1300, 640, 3.5, "yaw +30", true, "unconverged"}};
  const fs::path file = test::scratchDir() / "frames.csv";
  std::ofstream(file) << formatFramesCsv(rows);
  const FramesTable table = readFramesCsv(file);
  ASSERT_EQ(table.rows.size(), 2u);
  for (const char* column : kFrameColumns) EXPECT_TRUE(table.has(column)) << column;
  const FrameRow& r = table.rows[1];
  EXPECT_EQ(r.frame_index, 1u);
  EXPECT_EQ(r.frame_id, 41);
  EXPECT_DOUBLE_EQ(r.timestamp, 0.6);
  EXPECT_DOUBLE_EQ(r.fitness, 0.0123);
  EXPECT_DOUBLE_EQ(r.inlier_ratio, 0.875);
  EXPECT_EQ(r.iterations, 7);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.points_in, 1300u);
  EXPECT_EQ(r.points_used, 640u);
  EXPECT_DOUBLE_EQ(r.time_ms, 3.5);
  EXPECT_EQ(r.start, "yaw +30");
  EXPECT_TRUE(r.flagged);
  EXPECT_EQ(r.reason, "unconverged");
  EXPECT_TRUE(table.rows[0].converged);
  EXPECT_EQ(table.rows[0].reason, "");
}

TEST(FramesCsv, AReasonWithACommaOrAQuoteReadsBack) {
  const std::vector<FrameRow> rows = {
      {0, 7, 0.5, 0, 0, 0, true, 10, 10, 1, "prediction, then yaw +30", true, "motion: 12 m/s, \"implausible\""}};
  const fs::path file = test::scratchDir() / "frames.csv";
  std::ofstream(file) << formatFramesCsv(rows);
  const FramesTable table = readFramesCsv(file);
  ASSERT_EQ(table.rows.size(), 1u);
  EXPECT_EQ(table.rows[0].start, "prediction, then yaw +30");
  EXPECT_EQ(table.rows[0].reason, "motion: 12 m/s, \"implausible\"");
}

TEST(FramesCsv, OnlyFrameIdIsRequired) {
  const fs::path file = test::scratchDir() / "frames.csv";
  std::ofstream(file) << "frame_id,timestamp\r\n7,0.1\r\n9,0.2\r\n";
  const FramesTable table = readFramesCsv(file);
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(table.rows[1].frame_id, 9);
  EXPECT_EQ(table.rows[1].frame_index, 1u);
  EXPECT_TRUE(table.rows[1].converged);
  EXPECT_FALSE(table.rows[1].flagged);
  EXPECT_FALSE(table.has("fitness"));
}

TEST(FramesCsv, BadRowsNameFileAndLine) {
  const fs::path dir = test::scratchDir();
  const std::string header = "frame_index,frame_id,converged,flagged,reason\n";
  struct Case {
    std::string text, expected;
    std::size_t line;
  };
  const std::vector<Case> cases = {
      {"frame_index,timestamp\n0,0.1\n", "no frame_id column", 1},
      {header + "0,1,1,0,\n1,2,1,0\n", "expected 5 fields as in the header, got 4", 3},
      {header + "0,1,1,2,\n", "flagged must be 0 or 1", 2},
      {header + "0,1.5,1,0,\n", "frame_id is not an integer", 2},
      {header + "0,abc,1,0,\n", "frame_id is not a number", 2},
      {header + "1,1,1,0,\n", "frame_index 1 out of order", 2},
      {header + "-1,1,1,0,\n", "frame_index is not a count", 2},
      {header, "no frames", 0},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path file = dir / ("case" + std::to_string(i) + ".csv");
    std::ofstream(file) << cases[i].text;
    try {
      readFramesCsv(file);
      ADD_FAILURE() << cases[i].expected;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(cases[i].expected), std::string::npos) << e.what();
      EXPECT_EQ(e.line(), cases[i].line) << e.what();
    }
  }
}

TEST(LoopsCsv, WhatIsWrittenReadsBack) {
  const std::vector<LoopRow> rows = {
      {120, 14, 212.5, 1.25, 0.2125, 0.83, 0.41, -1, true, "accepted", 0.12, -0.03, 0.01, 1.5},
      {180, 30, 301, 2.5, 0.3, 0.2, 0.1, 0.19, false, "ambiguous: a place 14 m away fits, \"nearly\" as well", 0, 0, 0,
       0}};
  const fs::path file = test::scratchDir() / "loops.csv";
  std::ofstream(file) << formatLoopsCsv(rows);
  const std::vector<LoopRow> read = readLoopsCsv(file);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].query_frame, 120u);
  EXPECT_EQ(read[0].match_frame, 14u);
  EXPECT_DOUBLE_EQ(read[0].travel, 212.5);
  EXPECT_DOUBLE_EQ(read[0].odometry_gap, 1.25);
  EXPECT_DOUBLE_EQ(read[0].descriptor_distance, 0.2125);
  EXPECT_DOUBLE_EQ(read[0].inlier_ratio, 0.83);
  EXPECT_DOUBLE_EQ(read[0].constraint, 0.41);
  EXPECT_DOUBLE_EQ(read[0].runner_up_inlier_ratio, -1);
  EXPECT_TRUE(read[0].accepted);
  EXPECT_DOUBLE_EQ(read[0].x, 0.12);
  EXPECT_DOUBLE_EQ(read[0].y, -0.03);
  EXPECT_DOUBLE_EQ(read[0].z, 0.01);
  EXPECT_DOUBLE_EQ(read[0].yaw_deg, 1.5);
  EXPECT_FALSE(read[1].accepted);
  EXPECT_EQ(read[1].verdict, rows[1].verdict);
  EXPECT_DOUBLE_EQ(read[1].runner_up_inlier_ratio, 0.19);
}

TEST(LoopsCsv, BadRowsNameFileAndLine) {
  const fs::path dir = test::scratchDir();
  const std::string header = "query_frame,match_frame,accepted,verdict\n";
  struct Case {
    std::string text, expected;
    std::size_t line;
  };
  const std::vector<Case> cases = {
      {"query_frame,accepted\n1,1\n", "no match_frame column", 1},
      {header + "4,1,1,accepted\n5,2,1\n", "expected 4 fields as in the header, got 3", 3},
      {header + "4,1,yes,accepted\n", "accepted must be 0 or 1", 2},
      {header + "4,-1,1,accepted\n", "match_frame is not a count", 2},
      {header + "4,1,0,\"not closed\n", "a quoted field is not closed", 2},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path file = dir / ("loops" + std::to_string(i) + ".csv");
    std::ofstream(file) << cases[i].text;
    try {
      readLoopsCsv(file);
      ADD_FAILURE() << cases[i].expected;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(cases[i].expected), std::string::npos) << e.what();
      EXPECT_EQ(e.line(), cases[i].line) << e.what();
    }
  }
}

}  // namespace
}  // namespace lidarloc::results
