#pragma once
// An RGB image in memory (rows top to bottom), and PNG in and out.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "viz/figure.h"

class vtkImageData;

namespace lidarloc::viz {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3, row 0 at the top

  Color at(int x, int y) const {
    const std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * width + x) * 3];
    return {p[0] / 255.f, p[1] / 255.f, p[2] / 255.f};
  }
};

// Averages factor x factor blocks (the image sizes must be divisible by factor).
Image downsample(const Image& image, int factor);

// An 8-bit image of VTK (rows bottom to top, 3 or 4 components) as RGB rows from the top.
Image imageFromVtk(vtkImageData* data);

// PNG bytes with a tEXt chunk "Software: lidarloc", by which isLidarlocPng knows them.
std::string encodePng(const Image& image);
// True for a PNG file that encodePng wrote (lidarloc may replace it).
bool isLidarlocPng(const std::filesystem::path& path);
// Throws InputError naming the file when it is not a readable RGB(A) PNG.
Image readPng(const std::filesystem::path& path);

}  // namespace lidarloc::viz
