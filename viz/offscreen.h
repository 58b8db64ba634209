#pragma once
// The headless render backend: VTK drawing into an OSMesa (software OpenGL) context,
// with no X server and no DISPLAY. Only the headless executable and its tests link
// it (lidarloc_viz_offscreen): it binds the process's gl* and glX* symbols to OSMesa,
// which would break a real on-screen window in the same process.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "viz/figure.h"
#include "viz/image.h"

class vtkRenderer;

namespace lidarloc::viz {

class OffscreenRenderer {
 public:
  // Creates the OSMesa context (OpenGL 3.2 core); throws Error when it cannot.
  // supersampling: each figure is drawn this many times larger in both directions
  // and averaged down, which smooths lines, points and text (no multisampling in
  // OSMesa's framebuffer).
  explicit OffscreenRenderer(int supersampling = 2);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  // layout, when given, receives where each panel landed, in pixels of the image.
  Image render(const Figure& figure, ImageSize size = {}, FigureLayout* layout = nullptr);
  // Renders and writes a PNG atomically (no half-written file on failure).
  void writePng(const Figure& figure, const std::filesystem::path& path, ImageSize size = {},
                FigureLayout* layout = nullptr);

  // Renders renderers that are already built (viewports set) at exactly size,
  // without supersampling.
  Image render(const std::vector<vtkRenderer*>& renderers, ImageSize size);

  // The OpenGL renderer and version strings of the context, for reports.
  std::string glInfo() const;
  static std::string vtkVersion();

 private:
  struct Context;
  std::unique_ptr<Context> context_;
  int supersampling_;
};

}  // namespace lidarloc::viz
