# The headless CLI. (The interactive viewer is a separate executable: see viewer/.)
add_executable(lidarloc
  main.cpp
  cmd_info.cpp
  cmd_eval.cpp
  cmd_simulate.cpp
  cmd_view.cpp)
target_include_directories(lidarloc PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(lidarloc PRIVATE lidarloc::pipeline CLI11::CLI11)

find_package(Threads REQUIRED)
add_subdirectory(viewer)
# `lidarloc view` runs the viewer that sits beside it.
add_dependencies(lidarloc lidarloc-view)
