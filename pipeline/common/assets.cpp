#include "pipeline/common/assets.h"

#include <cstdlib>

#include "lidarloc/version.h"

namespace lidarloc {

std::filesystem::path assetsDir() {
  if (const char* env = std::getenv("LIDARLOC_ASSETS_DIR"); env && *env) return env;
  return kAssetsDir;
}

}  // namespace lidarloc
