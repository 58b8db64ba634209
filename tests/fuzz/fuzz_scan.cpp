// Fuzzes one scan reader (the extension is set at build time: .pcd, .ply or .bin).
// Any outcome but a point cloud or lidarloc::InputError is a bug: libFuzzer reports
// crashes, sanitizer findings, other exceptions and allocations beyond its limit.
#include "pipeline/common/error.h"
#include "pipeline/recording/scan_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = lidarloc::fuzz::inputFile(data, size, std::string("scan") + LIDARLOC_FUZZ_EXTENSION);
  try {
    const lidarloc::PointCloud cloud = lidarloc::readScan(path);
    if (cloud.empty() || cloud.intensity.size() != cloud.size() ||
        (cloud.hasTime() && cloud.time.size() != cloud.size()))
      __builtin_trap();  // readScan promises a non-empty cloud with matching channels
  } catch (const lidarloc::InputError&) {
  }
  return 0;
}
