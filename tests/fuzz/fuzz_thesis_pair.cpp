// Fuzzes the reader of the thesis' per-pair ICP result files.
#include "pipeline/common/error.h"
#include "pipeline/recording/thesis_pairs.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = lidarloc::fuzz::inputFile(data, size, "000041-000042.txt");
  try {
    lidarloc::readThesisPair(path);
  } catch (const lidarloc::InputError&) {
  }
  return 0;
}
