# The prior map's folder format alone: what figures and the viewer need to show a map.
add_library(lidarloc_prior_map STATIC prior_map.cpp)
target_link_libraries(lidarloc_prior_map PUBLIC lidarloc_recording nlohmann_json::nlohmann_json)

# Prior maps (`lidarloc map`), their accuracy (`map-eval`), localization in them
# (`lidarloc localize`) and loop closure (`lidarloc slam`, its pose graph by Ceres):
# built on the odometry's voxel map and alignment; no PCL.
find_package(Ceres REQUIRED)
add_library(lidarloc_localization STATIC
  map_building.cpp
  map_accuracy.cpp
  slam.cpp
  global_search.cpp
  localization_params.cpp
  map_tiles.cpp
  map_match.cpp
  start_search.cpp
  localizer.cpp
  localize_recording.cpp)
target_link_libraries(lidarloc_localization
  PUBLIC lidarloc_prior_map lidarloc_registration lidarloc_recording lidarloc_results lidarloc_simulation lidarloc_odometry
         nlohmann_json::nlohmann_json
  PRIVATE lidarloc_parameters TBB::tbb Ceres::ceres)
