# Google Benchmark programs: performance claims live here, not in unit tests.
add_executable(bench_raycast bench_raycast.cpp)
target_include_directories(bench_raycast PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_raycast PRIVATE lidarloc_simulation TBB::tbb benchmark::benchmark)
add_executable(bench_figures bench_figures.cpp)
target_include_directories(bench_figures PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_figures PRIVATE lidarloc_viz_offscreen lidarloc_recording benchmark::benchmark)
target_compile_definitions(bench_figures PRIVATE
  LIDARLOC_BENCH_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  LIDARLOC_CLI="$<TARGET_FILE:lidarloc>")
add_dependencies(bench_figures lidarloc)
add_executable(bench_odometry bench_odometry.cpp)
target_include_directories(bench_odometry PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_odometry PRIVATE lidarloc_odometry lidarloc_recording benchmark::benchmark)
target_compile_definitions(bench_odometry PRIVATE LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}")
add_executable(bench_readers bench_readers.cpp)
target_include_directories(bench_readers PRIVATE "${PROJECT_SOURCE_DIR}" ${PCL_INCLUDE_DIRS})
target_link_libraries(bench_readers PRIVATE lidarloc_recording pcl_io benchmark::benchmark)
add_executable(bench_global_start bench_global_start.cpp)
target_include_directories(bench_global_start PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_global_start PRIVATE lidarloc_localization)
add_executable(bench_realism bench_realism.cpp)
target_include_directories(bench_realism PRIVATE "${PROJECT_SOURCE_DIR}" ${PCL_INCLUDE_DIRS})
target_link_libraries(bench_realism PRIVATE lidarloc_simulation lidarloc_recording lidarloc_viz_offscreen pcl_kdtree)
target_compile_definitions(bench_realism PRIVATE LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}")
add_executable(bench_keyframes bench_keyframes.cpp)
target_link_libraries(bench_keyframes PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(bench_keyframes PRIVATE
  LIDARLOC_BENCH_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}"
  LIDARLOC_CLI="$<TARGET_FILE:lidarloc>"
  LIDARLOC_FULL_CLI="$<TARGET_FILE:lidarloc-full>")
add_dependencies(bench_keyframes lidarloc lidarloc-full)
# lidarloc sweep's cost beyond its cells' commands (issue 29's 0.3 s a cell).
add_executable(bench_sweep bench_sweep.cpp)
target_compile_definitions(bench_sweep PRIVATE
  LIDARLOC_BENCH_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  LIDARLOC_CLI="$<TARGET_FILE:lidarloc>")
add_dependencies(bench_sweep lidarloc)
# Loop closure and map accuracy (issue 30): slam beside the odometry, map-eval, loops
# against the ground truth.
add_executable(bench_slam bench_slam.cpp)
target_include_directories(bench_slam PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_slam PRIVATE lidarloc_recording nlohmann_json::nlohmann_json)
target_compile_definitions(bench_slam PRIVATE
  LIDARLOC_BENCH_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}"
  LIDARLOC_CLI="$<TARGET_FILE:lidarloc>")
add_dependencies(bench_slam lidarloc lidarloc-full)
