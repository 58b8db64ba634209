# libFuzzer targets of the readers of untrusted files, each run for a bounded time
# by ctest (label 'fuzz') from small seeds here and, when present, the shared data.
# Memory is limited to 1 GB: a reader that allocates more from a small file fails.
set(LIDARLOC_FUZZ_SECONDS 25 CACHE STRING "Seconds each fuzz test runs")

add_custom_target(lidarloc_fuzzers)
function(lidarloc_add_fuzzer name)
  cmake_parse_arguments(F "" "SEEDS" "SOURCES;LIBS;DEFINITIONS;SHARED_SEEDS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE ${F_DEFINITIONS})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(lidarloc_fuzzers ${name})
  set(corpora "${CMAKE_CURRENT_SOURCE_DIR}/seeds/${F_SEEDS}")
  foreach(dir ${F_SHARED_SEEDS})
    if(EXISTS "${LIDARLOC_SHARED_DATA_DIR}/${dir}")
      list(APPEND corpora "${LIDARLOC_SHARED_DATA_DIR}/${dir}")
    endif()
  endforeach()
  set(work "${CMAKE_CURRENT_BINARY_DIR}/corpus/${name}")
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
            sh -c "rm -rf '${work}' && mkdir -p '${work}' && exec \"$0\" \"$@\""
            $<TARGET_FILE:${name}> -max_total_time=${LIDARLOC_FUZZ_SECONDS} -rss_limit_mb=1024 -max_len=65536
            -timeout=10 -print_final_stats=1 ${work} ${corpora})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

lidarloc_add_fuzzer(fuzz_pcd SOURCES fuzz_scan.cpp LIBS lidarloc_recording DEFINITIONS LIDARLOC_FUZZ_EXTENSION=".pcd"
  SEEDS pcd SHARED_SEEDS mulran-kaist03)
lidarloc_add_fuzzer(fuzz_ply SOURCES fuzz_scan.cpp LIBS lidarloc_recording DEFINITIONS LIDARLOC_FUZZ_EXTENSION=".ply"
  SEEDS ply)
lidarloc_add_fuzzer(fuzz_bin SOURCES fuzz_scan.cpp LIBS lidarloc_recording DEFINITIONS LIDARLOC_FUZZ_EXTENSION=".bin"
  SEEDS bin)
lidarloc_add_fuzzer(fuzz_poses SOURCES fuzz_poses.cpp LIBS lidarloc_recording SEEDS poses
  SHARED_SEEDS kitti-odometry-gt)
lidarloc_add_fuzzer(fuzz_thesis_pair SOURCES fuzz_thesis_pair.cpp LIBS lidarloc_recording SEEDS thesis_pair
  SHARED_SEEDS thesis-carla/icp_results)
lidarloc_add_fuzzer(fuzz_config SOURCES fuzz_config.cpp LIBS lidarloc_parameters SEEDS config)
lidarloc_add_fuzzer(fuzz_pointcloud2 SOURCES fuzz_pointcloud2.cpp LIBS lidarloc_recording SEEDS pointcloud2)
lidarloc_add_fuzzer(fuzz_ros1_bag SOURCES fuzz_bag.cpp LIBS lidarloc_recording DEFINITIONS LIDARLOC_FUZZ_EXTENSION=".bag"
  SEEDS ros1_bag)
lidarloc_add_fuzzer(fuzz_mcap SOURCES fuzz_bag.cpp LIBS lidarloc_recording DEFINITIONS LIDARLOC_FUZZ_EXTENSION=".mcap"
  SEEDS mcap)
# ROS2 .db3 bags through SQLite; seeds made with the sqlite3 tool: a bag, its topics or
# messages as recursive views, a trigger, a table without its data column.
lidarloc_add_fuzzer(fuzz_db3 SOURCES fuzz_bag.cpp LIBS lidarloc_recording DEFINITIONS LIDARLOC_FUZZ_EXTENSION=".db3"
  SEEDS db3)
