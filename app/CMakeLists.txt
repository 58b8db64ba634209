# The headless CLI. (The interactive viewer is a separate executable: see viewer/.)
add_executable(lidarloc
  main.cpp
  cmd_info.cpp
  cmd_eval.cpp
  cmd_simulate.cpp
  cmd_run.cpp
  cmd_bench.cpp
  cmd_view.cpp)
target_include_directories(lidarloc PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(lidarloc PRIVATE lidarloc::pipeline CLI11::CLI11)
# bench finds the shared data sets here unless $LIDARLOC_DATA_DIR says otherwise.
target_compile_definitions(lidarloc PRIVATE LIDARLOC_DEFAULT_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}")

find_package(Threads REQUIRED)
add_subdirectory(viewer)
# `lidarloc view` runs the viewer that sits beside it.
add_dependencies(lidarloc lidarloc-view)
