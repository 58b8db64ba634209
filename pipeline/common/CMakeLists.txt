add_library(lidarloc_common STATIC
  error.cpp
  allocation.cpp
  progress.cpp
  atomic_output.cpp
  inputs.cpp
  text_lines.cpp
  json_io.cpp
  utc_time.cpp
  assets.cpp)
target_include_directories(lidarloc_common PUBLIC
  "${PROJECT_SOURCE_DIR}"
  "${PROJECT_BINARY_DIR}/pipeline/generated")
target_link_libraries(lidarloc_common PUBLIC nlohmann_json::nlohmann_json)
