find_package(benchmark REQUIRED)

add_executable(bench_odometry bench_odometry.cpp)
target_include_directories(bench_odometry PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_odometry PRIVATE lidarloc_odometry lidarloc_recording benchmark::benchmark)
target_compile_definitions(bench_odometry PRIVATE LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}")
