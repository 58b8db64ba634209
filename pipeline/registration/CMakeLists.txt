# Registration methods, their parameters and the runner behind `lidarloc run`.
# PCL's registration headers are compiled only in pcl_support.cpp, pcl_icp.cpp and
# pcl_gicp_ndt.cpp (each costs 30-60 s); everything else stays PCL-free.

# Parameter files and defaults: no PCL, so that the config fuzzer builds without it.
add_library(lidarloc_parameters STATIC parameters.cpp)
target_link_libraries(lidarloc_parameters PUBLIC lidarloc_common nlohmann_json::nlohmann_json PRIVATE yaml-cpp)

add_library(lidarloc_registration STATIC
  registry.cpp
  runner.cpp
  pcl_support.cpp
  pcl_icp.cpp
  pcl_gicp_ndt.cpp)
target_link_libraries(lidarloc_registration PUBLIC lidarloc_parameters lidarloc_recording lidarloc_odometry
  lidarloc_results nlohmann_json::nlohmann_json)
target_include_directories(lidarloc_registration PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(lidarloc_registration PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(lidarloc_registration PRIVATE
  pcl_common pcl_kdtree pcl_search pcl_filters pcl_features pcl_registration)
