# lidarloc-view: the interactive viewer, a separate executable on VTK's normal
# (GLX) OpenGL path. It must never link the OSMesa backend (lidarloc_viz_offscreen)
# or its faked glX* symbols: those belong to the headless `lidarloc-full` only.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel RenderingCore RenderingOpenGL2 RenderingUI InteractionStyle
  RenderingContextOpenGL2 RenderingFreeType)
find_package(glfw3 3.3 REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)

# What the viewer reads, free of GL, VTK and ImGui (tested on its own).
add_library(lidarloc_viewer_data STATIC
  run_data.cpp
  scan_store.cpp
  metrics_table.cpp
  plot_range.cpp
  viewer_model.cpp
  palette.cpp)
target_link_libraries(lidarloc_viewer_data PUBLIC lidarloc::pipeline lidarloc_viz_figures Threads::Threads)

add_executable(lidarloc-view
  main.cpp
  viewer_ui.cpp
  viewer_state.cpp
  method_tables.cpp
  vtk_view.cpp
  scene_layers.cpp
  time_plot.cpp)
target_link_libraries(lidarloc-view PRIVATE
  lidarloc_viewer_data
  lidarloc_plots
  lidarloc_viz_scenes
  CLI11::CLI11
  PkgConfig::IMGUI
  glfw
  OpenGL::GL
  ${CMAKE_DL_LIBS}
  VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingUI
  VTK::InteractionStyle VTK::RenderingContextOpenGL2 VTK::RenderingFreeType)
# Beside `lidarloc`, which runs it for `lidarloc view`.
set_target_properties(lidarloc-view PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/app")
# Without the object factories VTK creates base classes that draw nothing (the viz
# scenes' text and overlays need the context and font modules too).
vtk_module_autoinit(TARGETS lidarloc-view MODULES
  VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingUI VTK::InteractionStyle
  VTK::RenderingContextOpenGL2 VTK::RenderingFreeType)
