# plots/: lidarloc's figures defined from data (trajectories, errors, scans), the sets
# of figures of a recording or an evaluation, and the report that shows them. No VTK:
# viz/ draws what these describe.
add_library(lidarloc_plots STATIC
  figures.cpp
  figure_set.cpp
  report.cpp
  sweep_figures.cpp
  value_axis.cpp)
target_link_libraries(lidarloc_plots PUBLIC lidarloc_viz_figures lidarloc_recording lidarloc_evaluation
  PRIVATE lidarloc_simulation lidarloc_prior_map lidarloc_localization nlohmann_json::nlohmann_json)
