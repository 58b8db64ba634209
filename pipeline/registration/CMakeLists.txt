# Registration methods, their parameters and the runner behind `lidarloc run`.
# PCL's registration headers are compiled only in pcl_support.cpp, pcl_icp.cpp and
# pcl_gicp_ndt.cpp (each costs 30-60 s); everything else stays PCL-free.

# The interface every method implements (registration.h), apart from the method table
# that creates them, so that a method does not depend on the table that lists it.
add_library(lidarloc_registration_interface INTERFACE registration.h)
target_link_libraries(lidarloc_registration_interface INTERFACE lidarloc_recording lidarloc_geometry
  nlohmann_json::nlohmann_json)

# Parameter files and defaults: no PCL, so that the config fuzzer builds without it.
add_library(lidarloc_parameters STATIC parameters.cpp)
target_link_libraries(lidarloc_parameters PUBLIC lidarloc_common nlohmann_json::nlohmann_json PRIVATE yaml-cpp)

# The PCL methods behind the factories of pcl_methods.h.
add_library(lidarloc_pcl_methods STATIC
  pcl_support.cpp
  pcl_icp.cpp
  pcl_gicp_ndt.cpp)
target_link_libraries(lidarloc_pcl_methods PUBLIC lidarloc_registration_interface lidarloc_parameters lidarloc_recording
  lidarloc_geometry)
target_include_directories(lidarloc_pcl_methods PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(lidarloc_pcl_methods PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(lidarloc_pcl_methods PRIVATE
  pcl_common pcl_kdtree pcl_search pcl_filters pcl_features pcl_registration)
# The same factories without PCL, for an executable that sets LIDARLOC_WITHOUT_PCL
# (the lean `lidarloc` CLI): they hand the command to lidarloc-full.
add_library(lidarloc_pcl_methods_in_full_cli STATIC pcl_methods_in_full_cli.cpp)
target_link_libraries(lidarloc_pcl_methods_in_full_cli PUBLIC lidarloc_registration_interface lidarloc_recording
  lidarloc_geometry nlohmann_json::nlohmann_json)

# The method table and the runner. Each executable gets one of the two factory
# libraries above, chosen by its own LIDARLOC_WITHOUT_PCL property.
add_library(lidarloc_registration STATIC
  registry.cpp
  runner.cpp)
target_link_libraries(lidarloc_registration PUBLIC lidarloc_registration_interface lidarloc_parameters lidarloc_recording
  lidarloc_odometry
  lidarloc_results nlohmann_json::nlohmann_json
  $<IF:$<BOOL:$<TARGET_PROPERTY:LIDARLOC_WITHOUT_PCL>>,lidarloc_pcl_methods_in_full_cli,lidarloc_pcl_methods>)
