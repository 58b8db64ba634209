# viz/: VTK scenes and render backends.
#
# The boundary between the two OpenGL worlds of lidarloc, kept explicit here:
# - lidarloc_viz_figures: what a figure holds, as plain data (no VTK, no GL).
# - lidarloc_viz_scenes builds VTK renderers from figure descriptions and links VTK's
#   normal OpenGL rendering. It has no window or context of its own; the interactive
#   viewer links it with its GLFW window.
# - lidarloc_viz_offscreen renders those scenes headless through OSMesa. Linking it
#   makes the whole executable an OSMesa process: libOSMesa comes first so that every
#   gl* symbol binds to it, and the executable exports fake glX* functions for GLEW
#   (fake_glx.cpp). Only the headless `lidarloc-full` executable and its tests link it,
#   never the viewer.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel
  ChartsCore
  FiltersCore
  IOImage
  RenderingContext2D RenderingContextOpenGL2
  RenderingCore RenderingFreeType RenderingOpenGL2)
find_library(LIDARLOC_OSMESA_LIBRARY NAMES OSMesa REQUIRED)
find_path(LIDARLOC_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)

# Figure descriptions and colours: plain data, no VTK (plots/ and the app use them).
add_library(lidarloc_viz_figures STATIC palette.cpp)
target_link_libraries(lidarloc_viz_figures PUBLIC lidarloc_common Eigen3::Eigen)

add_library(lidarloc_viz_scenes STATIC
  image.cpp
  overlay.cpp
  chart_builder.cpp
  scene_builder.cpp
  scenes.cpp)
target_link_libraries(lidarloc_viz_scenes
  PUBLIC lidarloc_viz_figures VTK::CommonCore VTK::RenderingCore
  PRIVATE VTK::CommonDataModel VTK::ChartsCore VTK::FiltersCore VTK::IOImage VTK::RenderingContext2D
          VTK::RenderingContextOpenGL2 VTK::RenderingFreeType VTK::RenderingOpenGL2)
# Without the module factories VTK creates base classes that draw nothing.
vtk_module_autoinit(TARGETS lidarloc_viz_scenes MODULES ${VTK_LIBRARIES})

add_library(lidarloc_viz_offscreen STATIC
  offscreen.cpp
  osmesa_context.cpp
  fake_glx.cpp)
target_include_directories(lidarloc_viz_offscreen PRIVATE "${LIDARLOC_OSMESA_INCLUDE_DIR}")
# OSMesa first and not dropped by --as-needed (nothing names it directly but gl*).
target_link_libraries(lidarloc_viz_offscreen
  PUBLIC "-Wl,--no-as-needed" "${LIDARLOC_OSMESA_LIBRARY}" "-Wl,--as-needed"
         lidarloc_viz_scenes
  PRIVATE VTK::RenderingOpenGL2 VTK::IOImage)
vtk_module_autoinit(TARGETS lidarloc_viz_offscreen MODULES ${VTK_LIBRARIES})
# The executable must define and export the fake glX* functions so that GLEW's calls
# bind to them (-u pulls fake_glx.o out of the archive; nothing references it).
set(_lidarloc_fake_glx glXGetProcAddressARB glXGetProcAddress glXGetCurrentDisplay glXQueryVersion
    glXGetClientString)
foreach(_symbol IN LISTS _lidarloc_fake_glx)
  target_link_options(lidarloc_viz_offscreen INTERFACE
    "LINKER:--undefined=${_symbol}" "LINKER:--export-dynamic-symbol=${_symbol}")
endforeach()
