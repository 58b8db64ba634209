# lidarloc's own scan-to-map odometry (method `lidarloc`): Eigen and TBB, no PCL.
add_library(lidarloc_odometry STATIC
  voxel_index.cpp
  downsampling.cpp
  rigid_motion.cpp
  local_map.cpp
  scan_to_map.cpp
  lidarloc_odometry.cpp)
target_link_libraries(lidarloc_odometry
  PUBLIC lidarloc_registration_interface lidarloc_recording lidarloc_geometry nlohmann_json::nlohmann_json
  PRIVATE lidarloc_parameters TBB::tbb)
