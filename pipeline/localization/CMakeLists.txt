# Prior maps (`lidarloc map`) and localization in them (`lidarloc localize`): built
# on the odometry's voxel map and alignment; no PCL.
add_library(lidarloc_localization STATIC
  prior_map.cpp
  map_building.cpp
  global_search.cpp
  localizer.cpp)
target_link_libraries(lidarloc_localization
  PUBLIC lidarloc_registration lidarloc_recording lidarloc_simulation lidarloc_odometry nlohmann_json::nlohmann_json
  PRIVATE lidarloc_parameters TBB::tbb)
