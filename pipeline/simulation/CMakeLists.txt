# The built-in urban LIDAR simulator. Embree stays inside raycaster.cpp.
add_library(lidarloc_simulation STATIC
  mesh.cpp
  town.cpp
  town_spec.cpp
  vehicles.cpp
  route.cpp
  motion.cpp
  lidar.cpp
  raycaster.cpp
  simulation.cpp)
target_link_libraries(lidarloc_simulation
  PUBLIC lidarloc_recording
  PRIVATE embree TBB::tbb nlohmann_json::nlohmann_json)
