add_library(lidarloc_recording STATIC
  scan_io.cpp
  poses_io.cpp
  recording.cpp
  thesis_pairs.cpp)
target_link_libraries(lidarloc_recording PUBLIC lidarloc_geometry)
# PCL only inside scan_io.cpp: its headers cost a lot of compile time.
target_include_directories(lidarloc_recording PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(lidarloc_recording PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(lidarloc_recording PRIVATE pcl_common pcl_io)
