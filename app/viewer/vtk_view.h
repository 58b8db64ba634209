#pragma once
// A VTK render window drawing into the viewer's own OpenGL context (GLFW's), through
// vtkGenericOpenGLRenderWindow: VTK renders into its framebuffer and the viewer shows
// the colour texture as an image in the ImGui layout. Mouse input over that image is
// passed to VTK's trackball camera style (orbit, pan, zoom).
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "viz/image.h"

#include <vtkSmartPointer.h>

class vtkRenderer;
class vtkCamera;

namespace lidarloc::viewer {

class VtkView {
 public:
  // make_current makes the shared context current; is_current says whether it is.
  VtkView(std::function<void()> make_current, std::function<bool()> is_current);
  ~VtkView();
  VtkView(const VtkView&) = delete;
  VtkView& operator=(const VtkView&) = delete;

  // Renderers are drawn in the order added; each keeps its own viewport.
  vtkRenderer* addRenderer(double xmin, double ymin, double xmax, double ymax);
  // Null past the last one.
  vtkRenderer* renderer(int index = 0) const;
  // Replaces all renderers (a scene rebuilt by viz).
  void setRenderers(const std::vector<vtkSmartPointer<vtkRenderer>>& renderers);

  // Renders at size (pixels) into the view's framebuffer, unless nothing drawn has
  // changed since the last render (the texture still holds it).
  void render(int width, int height);
  // The OpenGL texture of the last render (rows bottom to top).
  std::uintptr_t texture() const;
  int width() const;
  int height() const;
  // The last render read back, for "save PNG".
  viz::Image readImage();

  enum class Button { Left, Middle, Right };
  // Positions in pixels from the image's top-left corner.
  void mouseButton(Button button, bool pressed, int x, int y, bool ctrl, bool shift);
  void mouseMove(int x, int y, bool ctrl, bool shift);
  void mouseWheel(double steps, int x, int y);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarloc::viewer
