#include <gtest/gtest.h>

#include "pipeline/recording/recording.h"
#include "tests/test_support.h"

using namespace lidarloc;

TEST(RecordingShared, MulranScanFolder) {
  LIDARLOC_REQUIRE_SHARED(dir, "mulran-kaist03");
  const Recording rec = Recording::open(dir);
  EXPECT_EQ(rec.layout(), Layout::ScanFolder);
  ASSERT_EQ(rec.size(), 21u);
  EXPECT_TRUE(rec.hasGroundTruth());
  const Frame f = rec.load(0);
  EXPECT_GT(f.cloud.size(), 10000u);
}
