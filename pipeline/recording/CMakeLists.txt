add_library(lidarloc_recording STATIC
  scan_io.cpp
  pcd_io.cpp
  ply_io.cpp
  poses_io.cpp
  recording.cpp
  thesis_pairs.cpp)
target_link_libraries(lidarloc_recording PUBLIC lidarloc_geometry)
# PCL only for its LZF decoder (pcd_io.cpp); the PCD reader itself is ours.
target_include_directories(lidarloc_recording PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(lidarloc_recording PRIVATE pcl_io)
