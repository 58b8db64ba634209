// The few GLX entry points GLEW calls in glewInit(), answered for an OSMesa context.
//
// Debian's VTK uses a GLEW built for GLX: glewInit() loads every function through
// glXGetProcAddressARB and then insists on a current GLX display. With no X server
// there is none, so the headless executable defines these functions itself and
// exports them (see viz/CMakeLists.txt): the dynamic linker then binds GLEW's calls
// here instead of to libGLX. This breaks any real GLX window in the same process,
// which is why only the headless executable links this file.
#include <GL/osmesa.h>

#include <cstring>

namespace {
// GLEW only checks that a display exists; it never dereferences it.
char g_dummy_display;
}  // namespace

extern "C" {

using LidarlocGlxProc = void (*)();

void* glXGetCurrentDisplay() { return &g_dummy_display; }

int glXQueryVersion(void*, int* major, int* minor) {
  if (major) *major = 1;
  if (minor) *minor = 4;
  return 1;
}

// No GLX extensions: GLEW then loads none of its GLX extension functions.
const char* glXGetClientString(void*, int) { return ""; }

LidarlocGlxProc glXGetProcAddressARB(const unsigned char* name) {
  const char* n = reinterpret_cast<const char*>(name);
  if (std::strcmp(n, "glXGetCurrentDisplay") == 0) return reinterpret_cast<LidarlocGlxProc>(&glXGetCurrentDisplay);
  return reinterpret_cast<LidarlocGlxProc>(OSMesaGetProcAddress(n));
}

LidarlocGlxProc glXGetProcAddress(const unsigned char* name) { return glXGetProcAddressARB(name); }

}  // extern "C"
