#pragma once
#include <filesystem>

#include "app/viewer/vtk_view.h"

namespace lidarloc::viewer {

// Writes an RGB image as PNG, atomically (no half-written file on failure).
void writePng(const std::filesystem::path& path, const RgbImage& image);

}  // namespace lidarloc::viewer
