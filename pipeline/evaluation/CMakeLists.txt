# Trajectory evaluation: the thesis' metrics, ATE/RPE with alignment, KITTI drift. No PCL.
add_library(lidarloc_evaluation STATIC
  trajectory.cpp
  association.cpp
  metrics.cpp
  evaluation.cpp
  report.cpp)
target_link_libraries(lidarloc_evaluation PUBLIC lidarloc_recording lidarloc_results nlohmann_json::nlohmann_json
  PRIVATE lidarloc_prior_map)
