#include "app/viewer/png_file.h"

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkUnsignedCharArray.h>

#include <cstring>
#include <string>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"

namespace lidarloc::viewer {

void writePng(const std::filesystem::path& path, const RgbImage& image) {
  if (image.width <= 0 || image.height <= 0) throw Error("cannot write " + path.string() + ": empty image");
  vtkNew<vtkImageData> data;
  data->SetDimensions(image.width, image.height, 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* pixels = static_cast<std::uint8_t*>(data->GetScalarPointer());
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  // VTK images run bottom to top.
  for (int y = 0; y < image.height; ++y)
    std::memcpy(pixels + (image.height - 1 - y) * row, &image.rgb[y * row], row);
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputData(data);
  writer->WriteToMemoryOn();
  writer->Write();
  vtkUnsignedCharArray* png = writer->GetResult();
  if (!png || png->GetNumberOfValues() == 0) throw Error("cannot encode " + path.string() + " as PNG");
  writeFileAtomically(path, std::string(reinterpret_cast<const char*>(png->GetPointer(0)),
                                        static_cast<std::size_t>(png->GetNumberOfValues())));
}

}  // namespace lidarloc::viewer
