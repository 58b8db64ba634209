// Fuzzes parameter files: the first byte picks YAML or JSON; every section is then
// merged with the built-in defaults as `lidarloc run --config` does.
#include "pipeline/common/error.h"
#include "pipeline/registration/parameters.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto path = lidarloc::fuzz::inputFile(data + 1, size - 1, data[0] % 2 ? "config.yaml" : "config.json");
  try {
    lidarloc::ParameterOverrides overrides;
    overrides.addFile(path);
    const lidarloc::ParameterDefaults& defaults = lidarloc::ParameterDefaults::builtin();
    for (const std::string& section : overrides.sections())
      if (defaults.has(section)) defaults.merged(section, overrides.section(section));
  } catch (const lidarloc::Error&) {
  }
  return 0;
}
