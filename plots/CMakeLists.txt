# plots/: lidarloc's figures defined from data (trajectories, errors, scans). No VTK:
# viz/ draws what these functions describe.
add_library(lidarloc_plots STATIC figures.cpp)
target_link_libraries(lidarloc_plots PUBLIC lidarloc_viz_figures lidarloc_recording)
