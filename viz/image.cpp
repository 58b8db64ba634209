#include "viz/image.h"

#include <vtkImageData.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>

#include <cstring>
#include <fstream>

#include "pipeline/common/error.h"

namespace lidarloc::viz {
namespace {
constexpr const char* kSoftwareKey = "Software";
constexpr const char* kSoftwareName = "lidarloc";
}  // namespace

Image downsample(const Image& image, int factor) {
  if (factor <= 1) return image;
  Image out;
  out.width = image.width / factor;
  out.height = image.height / factor;
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  const int area = factor * factor;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int dy = 0; dy < factor; ++dy) {
          const std::uint8_t* row =
              &image.rgb[(static_cast<std::size_t>(y * factor + dy) * image.width + x * factor) * 3];
          for (int dx = 0; dx < factor; ++dx) sum += row[dx * 3 + c];
        }
        out.rgb[(static_cast<std::size_t>(y) * out.width + x) * 3 + c] =
            static_cast<std::uint8_t>((sum + area / 2) / area);
      }
  return out;
}

Image imageFromVtk(vtkImageData* data) {
  int dims[3];
  data->GetDimensions(dims);
  Image image;
  image.width = dims[0];
  image.height = dims[1];
  image.rgb.resize(static_cast<std::size_t>(image.width) * image.height * 3);
  const int components = data->GetNumberOfScalarComponents();
  const auto* src = static_cast<const unsigned char*>(data->GetScalarPointer());
  for (int y = 0; y < image.height; ++y) {
    const unsigned char* row = src + static_cast<std::size_t>(image.height - 1 - y) * image.width * components;
    unsigned char* out = &image.rgb[static_cast<std::size_t>(y) * image.width * 3];
    for (int x = 0; x < image.width; ++x) std::memcpy(out + x * 3, row + x * components, 3);
  }
  return image;
}

std::string encodePng(const Image& image) {
  auto data = vtkSmartPointer<vtkImageData>::New();
  data->SetDimensions(image.width, image.height, 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* dst = static_cast<unsigned char*>(data->GetScalarPointer());
  const std::size_t row_bytes = static_cast<std::size_t>(image.width) * 3;
  // VTK's rows run bottom to top.
  for (int y = 0; y < image.height; ++y)
    std::memcpy(dst + (image.height - 1 - y) * row_bytes, &image.rgb[y * row_bytes], row_bytes);
  auto writer = vtkSmartPointer<vtkPNGWriter>::New();
  writer->SetInputData(data);
  writer->AddText(kSoftwareKey, kSoftwareName);
  writer->WriteToMemoryOn();
  writer->Write();
  vtkUnsignedCharArray* bytes = writer->GetResult();
  if (!bytes || bytes->GetNumberOfValues() == 0) throw Error("PNG encoding failed");
  return std::string(reinterpret_cast<const char*>(bytes->GetPointer(0)),
                     static_cast<std::size_t>(bytes->GetNumberOfValues()));
}

bool isLidarlocPng(const std::filesystem::path& path) {
  // The text chunk comes right after the header chunk, before any image data.
  std::ifstream in(path, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const std::string chunk = std::string("tEXt") + kSoftwareKey + '\0' + kSoftwareName;
  return head.rfind("\x89PNG\r\n\x1a\n", 0) == 0 && head.find(chunk) != std::string::npos;
}

Image readPng(const std::filesystem::path& path) {
  auto reader = vtkSmartPointer<vtkPNGReader>::New();
  if (!reader->CanReadFile(path.c_str())) throw InputError(path, "not a readable PNG file");
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* data = reader->GetOutput();
  const int components = data->GetNumberOfScalarComponents();
  if (data->GetScalarType() != VTK_UNSIGNED_CHAR || components < 3)
    throw InputError(path, "PNG is not 8-bit RGB or RGBA");
  return imageFromVtk(data);
}

}  // namespace lidarloc::viz
