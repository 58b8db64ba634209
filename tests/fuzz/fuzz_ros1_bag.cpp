// Fuzzes whole ROS1 bags: rosbag_storage's container reading (index, chunks, bz2/lz4)
// and lidarloc's topic choice, ground truth and cloud decoding behind Recording::open
// and load. Any outcome but a recording or lidarloc::InputError is a bug.
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"
#include "pipeline/recording/recording.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = (lidarloc::Progress::setQuiet(true), true);
  (void)quiet;
  const auto path = lidarloc::fuzz::inputFile(data, size, "input.bag");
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
