# Google Benchmark programs: performance claims live here, not in unit tests.
add_executable(bench_raycast bench_raycast.cpp)
target_include_directories(bench_raycast PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_raycast PRIVATE lidarloc_simulation TBB::tbb benchmark::benchmark)
