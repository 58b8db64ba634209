#pragma once
#include <filesystem>

namespace lidarloc {

// The assets folder (towns, default configs): $LIDARLOC_ASSETS_DIR if set, else the
// source tree's assets/ that this build was configured from.
std::filesystem::path assetsDir();

}  // namespace lidarloc
