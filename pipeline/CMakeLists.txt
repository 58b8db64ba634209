# pipeline/: data, registration and evaluation. One static library per concern;
# lidarloc::pipeline bundles them for the applications.
configure_file(common/version.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/lidarloc/version.h" @ONLY)

add_subdirectory(common)
add_subdirectory(geometry)
add_subdirectory(recording)
add_subdirectory(simulation)
add_subdirectory(results)
add_subdirectory(registration/odometry)
add_subdirectory(registration)
add_subdirectory(evaluation)
add_subdirectory(localization)
add_subdirectory(sweep)

add_library(lidarloc_pipeline INTERFACE)
target_link_libraries(lidarloc_pipeline INTERFACE
  lidarloc_common lidarloc_geometry lidarloc_recording lidarloc_simulation lidarloc_odometry
  lidarloc_registration lidarloc_evaluation lidarloc_results lidarloc_localization lidarloc_sweep)
add_library(lidarloc::pipeline ALIAS lidarloc_pipeline)
