# The headless CLI. (The interactive viewer is a separate executable: see viewer/.)
add_executable(lidarloc
  main.cpp
  cmd_info.cpp
  cmd_eval.cpp
  cmd_simulate.cpp
  cmd_run.cpp
  cmd_map.cpp
  cmd_localize.cpp
  cmd_bench.cpp
  cmd_demo.cpp
  cmd_render.cpp
  cmd_report.cpp
  figure_output.cpp
  cmd_view.cpp)
target_include_directories(lidarloc PRIVATE "${PROJECT_SOURCE_DIR}")
# The headless renderer first: it makes this an OSMesa process (see viz/CMakeLists.txt).
target_link_libraries(lidarloc PRIVATE lidarloc_viz_offscreen lidarloc_plots lidarloc::pipeline CLI11::CLI11)
vtk_module_autoinit(TARGETS lidarloc MODULES VTK::RenderingOpenGL2 VTK::RenderingContextOpenGL2 VTK::RenderingFreeType)
# bench finds the shared data sets here unless $LIDARLOC_DATA_DIR says otherwise.
target_compile_definitions(lidarloc PRIVATE LIDARLOC_DEFAULT_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}")

find_package(Threads REQUIRED)
add_subdirectory(viewer)
# `lidarloc view` runs the viewer that sits beside it.
add_dependencies(lidarloc lidarloc-view)
