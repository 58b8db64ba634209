add_library(lidarloc_recording STATIC
  plain_decimal_lines.cpp
  scan_io.cpp
  pcd_io.cpp
  ply_io.cpp
  poses_io.cpp
  recording.cpp
  scan_read_ahead.cpp
  pointcloud2.cpp
  bag_recording.cpp
  ros1_bag.cpp
  ros2_bag.cpp
  ros2_messages.cpp
  mcap_bag.cpp
  thesis_pairs.cpp)
target_link_libraries(lidarloc_recording PUBLIC lidarloc_geometry)
if(LIDARLOC_PORTABLE_LINE_READER)
  set_source_files_properties(plain_decimal_lines.cpp PROPERTIES COMPILE_DEFINITIONS LIDARLOC_PORTABLE_LINE_READER)
endif()
# ASCII bodies parsed in parallel (scan_io.cpp).
target_link_libraries(lidarloc_recording PRIVATE TBB::tbb)
# The read-ahead thread (scan_read_ahead.cpp).
find_package(Threads REQUIRED)
target_link_libraries(lidarloc_recording PUBLIC Threads::Threads)
# ASCII numbers (scan_io.cpp): header-only.
find_package(FastFloat REQUIRED)
target_link_libraries(lidarloc_recording PRIVATE FastFloat::fast_float)
# PCD binary_compressed (pcd_io.cpp): liblzf, the LZF that PCL's writer uses (PCL's own
# copy lives in pcl_io, which loads VTK and 60 more libraries at start).
find_package(liblzf REQUIRED)
target_link_libraries(lidarloc_recording PRIVATE liblzf::liblzf)
# ROS1 bags through Debian's rosbag_storage and ROS message headers (ros1_bag.cpp and
# pointcloud2.cpp only). Its pkg-config file names pluginlib, which Debian does not
# ship as a .pc: the libraries are found directly.
find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
# rosbag/bag.h includes pluginlib and what it includes, which Debian installs one folder
# deeper (/usr/include/<package>/<package>/).
set(ROS_INCLUDE_DIRS ${ROSBAG_INCLUDE_DIR})
foreach(ros_header pluginlib/class_loader.hpp class_loader/class_loader.hpp rcpputils/shared_library.hpp
                   rcutils/allocator.h ament_index_cpp/get_package_prefix.hpp)
  get_filename_component(ros_package ${ros_header} DIRECTORY)
  find_path(ROS_${ros_package}_INCLUDE_DIR ${ros_header} PATH_SUFFIXES ${ros_package} REQUIRED)
  list(APPEND ROS_INCLUDE_DIRS ${ROS_${ros_package}_INCLUDE_DIR})
endforeach()
# Compressed chunks are decompressed once more to be checked: bz2 and ROS's own lz4 streams.
find_package(BZip2 REQUIRED)
target_link_libraries(lidarloc_recording PRIVATE BZip2::BZip2)
foreach(ros_lib rosbag_storage roslz4 roscpp_serialization rostime cpp_common console_bridge)
  find_library(ROS_${ros_lib}_LIBRARY ${ros_lib} REQUIRED)
  target_link_libraries(lidarloc_recording PRIVATE ${ROS_${ros_lib}_LIBRARY})
endforeach()
target_include_directories(lidarloc_recording SYSTEM PRIVATE ${ROS_INCLUDE_DIRS})
# ROS2 bags' .db3 files through SQLite.
find_package(SQLite3 REQUIRED)
target_link_libraries(lidarloc_recording PRIVATE SQLite::SQLite3)
# ROS2 bags' .mcap files: their chunks' lz4 (frame) and zstd compression.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIDARLOC_COMPRESSION REQUIRED IMPORTED_TARGET libzstd liblz4)
target_link_libraries(lidarloc_recording PRIVATE PkgConfig::LIDARLOC_COMPRESSION)
