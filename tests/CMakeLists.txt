include(GoogleTest)

# lidarloc_add_test(<name> SOURCES ... LIBS ...): one GoogleTest binary, its tests
# registered with ctest. Tests find the shared data and assets through definitions.
function(lidarloc_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    LIDARLOC_SHARED_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}"
    LIDARLOC_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
    LIDARLOC_CLI="$<TARGET_FILE:lidarloc>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

lidarloc_add_test(test_geometry SOURCES test_geometry.cpp LIBS lidarloc_geometry)
lidarloc_add_test(test_output SOURCES test_output.cpp LIBS lidarloc_common)
lidarloc_add_test(test_recording SOURCES test_recording.cpp LIBS lidarloc_recording ${PCL_LIBRARIES})
target_include_directories(test_recording PRIVATE ${PCL_INCLUDE_DIRS})
lidarloc_add_test(test_cli SOURCES test_cli.cpp LIBS)
add_dependencies(test_cli lidarloc)
lidarloc_add_test(test_evaluation SOURCES test_evaluation.cpp LIBS lidarloc_evaluation)
add_dependencies(test_evaluation lidarloc)  # the CLI tests run it
lidarloc_add_test(test_simulation SOURCES test_simulation.cpp LIBS lidarloc_simulation TBB::tbb)
target_compile_definitions(test_simulation PRIVATE LIDARLOC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_dependencies(test_simulation lidarloc)
lidarloc_add_test(test_registration_methods SOURCES test_registration_methods.cpp LIBS lidarloc_registration)
lidarloc_add_test(test_registration_runner SOURCES test_registration_runner.cpp LIBS lidarloc_registration)
lidarloc_add_test(test_cli_run SOURCES test_cli_run.cpp LIBS lidarloc_recording nlohmann_json::nlohmann_json)
add_dependencies(test_cli_run lidarloc)
lidarloc_add_test(test_offscreen SOURCES test_offscreen.cpp LIBS lidarloc_viz_offscreen VTK::FiltersSources)
vtk_module_autoinit(TARGETS test_offscreen MODULES VTK::RenderingOpenGL2)
lidarloc_add_test(test_figures SOURCES test_figures.cpp LIBS lidarloc_plots lidarloc_viz_offscreen)
lidarloc_add_test(test_report SOURCES test_report.cpp LIBS lidarloc_plots lidarloc_viz_scenes)
add_dependencies(test_report lidarloc)  # runs the CLI
lidarloc_add_test(test_odometry SOURCES test_odometry.cpp LIBS lidarloc_odometry lidarloc_recording)

# The viewer: its data layer, and its window under Xvfb (skipped without xvfb-run).
lidarloc_add_test(test_viewer SOURCES test_viewer.cpp LIBS lidarloc_viewer_data lidarloc_viz_scenes)
target_compile_definitions(test_viewer PRIVATE LIDARLOC_VIEWER="$<TARGET_FILE:lidarloc-view>")
add_dependencies(test_viewer lidarloc-view lidarloc)
