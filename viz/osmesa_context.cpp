#include "viz/osmesa_context.h"

#include <GL/osmesa.h>

#include "pipeline/common/error.h"

namespace lidarloc::viz {

OsMesaContext::OsMesaContext() {
  const int attributes[] = {OSMESA_FORMAT,
                            OSMESA_RGBA,
                            OSMESA_DEPTH_BITS,
                            24,
                            OSMESA_STENCIL_BITS,
                            8,
                            OSMESA_PROFILE,
                            OSMESA_CORE_PROFILE,
                            OSMESA_CONTEXT_MAJOR_VERSION,
                            3,
                            OSMESA_CONTEXT_MINOR_VERSION,
                            2,
                            0};
  context_ = OSMesaCreateContextAttribs(attributes, nullptr);
  if (!context_)
    throw Error(
        "cannot create an OSMesa OpenGL 3.2 core context for headless rendering "
        "(is Mesa's libOSMesa installed?)");
}

OsMesaContext::~OsMesaContext() { OSMesaDestroyContext(static_cast<OSMesaContext>(context_)); }

void OsMesaContext::bind(int width, int height) {
  width_ = width;
  height_ = height;
  buffer_.assign(static_cast<std::size_t>(width) * height * 4, 0);
  makeCurrent();
}

void OsMesaContext::makeCurrent() {
  if (!OSMesaMakeCurrent(static_cast<OSMesaContext>(context_), buffer_.data(), GL_UNSIGNED_BYTE, width_, height_))
    throw Error("OSMesaMakeCurrent failed for a " + std::to_string(width_) + "x" + std::to_string(height_) + " image");
}

bool OsMesaContext::isCurrent() const { return OSMesaGetCurrentContext() == context_; }

std::string OsMesaContext::describe() {
  if (buffer_.empty()) bind(1, 1);
  makeCurrent();
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return std::string(renderer ? renderer : "unknown renderer") + ", OpenGL " + (version ? version : "unknown");
}

}  // namespace lidarloc::viz
