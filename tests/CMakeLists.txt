include(GoogleTest)

# lidarloc_add_test(<name> [PIPELINE] SOURCES ... LIBS ...): one GoogleTest binary, its
# tests registered with ctest. Tests find the shared data and assets through
# definitions. PIPELINE tests (no rendering) are labelled 'sanitize': the sanitizer
# build runs them (all but the *Cli* suites, which need the CLI) and the target
# lidarloc_sanitize_tests builds them.
add_custom_target(lidarloc_sanitize_tests)
function(lidarloc_add_test name)
  cmake_parse_arguments(T "PIPELINE" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}"
    LIDARLOC_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
    LIDARLOC_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    LIDARLOC_CLI="$<TARGET_FILE:lidarloc>")
  if(T_PIPELINE)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS sanitize ${T_PROPERTIES})
    add_dependencies(lidarloc_sanitize_tests ${name})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${T_PROPERTIES})
  endif()
endfunction()

# Tests that also run the CLI build it first (not in the sanitizer build, which
# skips them).
function(lidarloc_test_runs_cli name)
  if(NOT LIDARLOC_SANITIZE)
    add_dependencies(${name} lidarloc)
  endif()
endfunction()

lidarloc_add_test(test_geometry PIPELINE SOURCES test_geometry.cpp LIBS lidarloc_geometry)
lidarloc_add_test(test_output PIPELINE SOURCES test_output.cpp LIBS lidarloc_common)
lidarloc_add_test(test_results PIPELINE SOURCES test_results.cpp LIBS lidarloc_results)
lidarloc_add_test(test_recording PIPELINE SOURCES test_recording.cpp LIBS lidarloc_recording ${PCL_LIBRARIES} TBB::tbb)
# Bags written at test time: ROS1 by python3-rosbag (Debian's ROS1 tools run with
# /usr/bin/python3), ROS2 by node with the packages scripts/setup installs.
# The ROS1 chunk test compresses chunks itself, as rosbag_storage does.
find_package(BZip2 REQUIRED)
find_library(ROSLZ4_LIBRARY roslz4 REQUIRED)
lidarloc_add_test(test_bags PIPELINE SOURCES test_bags.cpp LIBS lidarloc_recording nlohmann_json::nlohmann_json
  BZip2::BZip2 ${ROSLZ4_LIBRARY})
target_compile_definitions(test_bags PRIVATE
  LIDARLOC_ROS1_BAG_WRITER="${CMAKE_CURRENT_SOURCE_DIR}/bag_writers/ros1_bag_from_json.py"
  LIDARLOC_ROS2_BAG_WRITER="${CMAKE_CURRENT_SOURCE_DIR}/bag_writers/ros2_bag_from_json.js")
lidarloc_test_runs_cli(test_bags)
target_include_directories(test_recording PRIVATE ${PCL_INCLUDE_DIRS})
lidarloc_add_test(test_cli SOURCES test_cli.cpp LIBS)
add_dependencies(test_cli lidarloc)
lidarloc_add_test(test_evaluation PIPELINE SOURCES test_evaluation.cpp LIBS lidarloc_evaluation)
lidarloc_add_test(test_evaluation_kitti PIPELINE SOURCES test_evaluation_kitti.cpp LIBS lidarloc_evaluation)
lidarloc_test_runs_cli(test_evaluation)
lidarloc_add_test(test_simulation PIPELINE SOURCES test_simulation.cpp LIBS lidarloc_simulation TBB::tbb)
target_compile_definitions(test_simulation PRIVATE LIDARLOC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
lidarloc_test_runs_cli(test_simulation)
lidarloc_add_test(test_registration_methods PIPELINE SOURCES test_registration_methods.cpp LIBS lidarloc_registration)
lidarloc_add_test(test_registration_runner PIPELINE SOURCES test_registration_runner.cpp LIBS lidarloc_registration)
lidarloc_add_test(test_cli_run SOURCES test_cli_run.cpp LIBS lidarloc_recording nlohmann_json::nlohmann_json)
add_dependencies(test_cli_run lidarloc)
# Outputs against hostile inputs and crashes; the full-disk and kill cases use unshare
# (a tmpfs of their own) and strace (a SIGKILL injected at each rename).
lidarloc_add_test(test_cli_trust SOURCES test_cli_trust.cpp LIBS lidarloc_recording)
add_dependencies(test_cli_trust lidarloc lidarloc-full)
lidarloc_add_test(test_offscreen SOURCES test_offscreen.cpp LIBS lidarloc_viz_offscreen VTK::FiltersSources)
vtk_module_autoinit(TARGETS test_offscreen MODULES VTK::RenderingOpenGL2)
lidarloc_add_test(test_figures SOURCES test_figures.cpp LIBS lidarloc_plots lidarloc_viz_offscreen)
lidarloc_add_test(test_report SOURCES test_report.cpp LIBS lidarloc_plots lidarloc_viz_scenes)
add_dependencies(test_report lidarloc)  # runs the CLI
lidarloc_add_test(test_localization PIPELINE SOURCES test_localization.cpp LIBS lidarloc_localization)
target_compile_definitions(test_localization PRIVATE LIDARLOC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
lidarloc_test_runs_cli(test_localization)
lidarloc_add_test(test_map_accuracy PIPELINE SOURCES test_map_accuracy.cpp LIBS lidarloc_localization)
target_compile_definitions(test_map_accuracy PRIVATE LIDARLOC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
lidarloc_test_runs_cli(test_map_accuracy)
lidarloc_add_test(test_slam PIPELINE SOURCES test_slam.cpp LIBS lidarloc_localization lidarloc_parameters)
target_compile_definitions(test_slam PRIVATE LIDARLOC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
lidarloc_test_runs_cli(test_slam)
lidarloc_add_test(test_odometry PIPELINE SOURCES test_odometry.cpp LIBS lidarloc_odometry lidarloc_recording)
lidarloc_add_test(test_odometry_internals PIPELINE SOURCES test_odometry_internals.cpp LIBS lidarloc_odometry)
lidarloc_add_test(test_sweep PIPELINE SOURCES test_sweep.cpp LIBS lidarloc_sweep lidarloc_parameters)
lidarloc_test_runs_cli(test_sweep)
# The Slurm engine on a real single-node cluster (slurm/cluster.sh), one test at a time:
# each starts the cluster on the same ports.
lidarloc_add_test(test_sweep_slurm SOURCES test_sweep_slurm.cpp LIBS lidarloc_common PROPERTIES RESOURCE_LOCK slurm_cluster)
add_dependencies(test_sweep_slurm lidarloc lidarloc-full)

# The viewer: its data layer, and its window under Xvfb (skipped without xvfb-run).
lidarloc_add_test(test_viewer SOURCES test_viewer.cpp LIBS lidarloc_viewer_data lidarloc_viz_scenes)
target_compile_definitions(test_viewer PRIVATE LIDARLOC_VIEWER="$<TARGET_FILE:lidarloc-view>")
add_dependencies(test_viewer lidarloc-view lidarloc)

# The layering: each include is of the target itself or of one it links, and the
# targets form no cycle (check_layering.py, from what CMakeLists.txt wrote to
# layering.json).
add_test(NAME Layering.EveryIncludeIsOfALinkedTarget
  COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/check_layering.py" "${PROJECT_BINARY_DIR}/layering.json"
          "${PROJECT_SOURCE_DIR}")
