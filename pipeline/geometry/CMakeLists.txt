add_library(lidarloc_geometry STATIC
  pose.cpp
  carla.cpp)
target_link_libraries(lidarloc_geometry PUBLIC lidarloc_common Eigen3::Eigen)
