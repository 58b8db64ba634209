# The headless CLI. (The interactive viewer is a separate executable: see viz/.)
add_executable(lidarloc
  main.cpp
  cmd_info.cpp
  cmd_eval.cpp
  cmd_simulate.cpp)
target_include_directories(lidarloc PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(lidarloc PRIVATE lidarloc::pipeline CLI11::CLI11)
