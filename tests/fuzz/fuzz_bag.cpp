// Fuzzes whole bag files (the extension is set at build time: .bag for ROS1, through
// rosbag_storage's index, chunks and bz2/lz4; .mcap for ROS2's MCAP, read by our own
// code with lz4/zstd chunks; .db3 for ROS2's SQLite storage) and the topic choice, ground truth and cloud decoding
// behind Recording::open and load. Any outcome but a recording or lidarloc::InputError
// is a bug.
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/recording/recording.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = (lidarloc::Progress::setQuiet(true), true);
  (void)quiet;
  const auto path = lidarloc::fuzz::inputFile(data, size, std::string("input") + LIDARLOC_FUZZ_EXTENSION);
  try {
    const lidarloc::Recording recording = lidarloc::Recording::open(path);
    for (std::size_t i = 0; i < recording.size() && i < 4; ++i) {
      const lidarloc::Frame frame = recording.load(i);
      if (frame.cloud.empty()) __builtin_trap();  // load promises a non-empty scan
    }
  } catch (const lidarloc::InputError&) {
  }
  return 0;
}
