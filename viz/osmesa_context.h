#pragma once
// A thin owner of an OSMesa context, kept apart from VTK's headers: GLEW's gl.h and
// Mesa's osmesa.h do not mix in one translation unit.
#include <string>
#include <vector>

namespace lidarloc::viz {

class OsMesaContext {
 public:
  // An OpenGL 3.2 core context with RGBA colour, 24-bit depth and 8-bit stencil;
  // throws Error when OSMesa cannot create one.
  OsMesaContext();
  ~OsMesaContext();
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;

  // Makes the context current on a fresh RGBA buffer of this size.
  void bind(int width, int height);
  // Makes it current again on the buffer of the last bind().
  void makeCurrent();
  bool isCurrent() const;
  // "renderer, OpenGL version" of the context.
  std::string describe();

 private:
  void* context_ = nullptr;
  std::vector<unsigned char> buffer_;
  int width_ = 0;
  int height_ = 0;
};

}  // namespace lidarloc::viz
