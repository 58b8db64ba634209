# The headless CLI, as two executables with the same command line. (The interactive
# viewer is a third: see viewer/.)
# - lidarloc: what users run. It links neither PCL's registration methods nor the
#   rendering layer (VTK, OSMesa and through it LLVM: over a hundred libraries, most of
#   the 0.25 s its start took), and runs lidarloc-full for demo, render, report,
#   map-eval and the PCL methods.
# - lidarloc-full: every command with everything linked.
set(lidarloc_command_sources
  command_line.cpp
  sibling_executable.cpp
  cmd_info.cpp
  cmd_eval.cpp
  cmd_simulate.cpp
  cmd_run.cpp
  cmd_map.cpp
  cmd_localize.cpp
  cmd_slam.cpp
  cmd_bench.cpp
  cmd_sweep.cpp
  sweep/sweep_folder.cpp
  sweep/slurm_engine.cpp
  cmd_view.cpp)
set(lidarloc_command_libraries lidarloc_common lidarloc_geometry lidarloc_recording lidarloc_simulation
  lidarloc_odometry lidarloc_registration lidarloc_evaluation lidarloc_results lidarloc_localization lidarloc_sweep
  lidarloc_parameters CLI11::CLI11)

add_executable(lidarloc main.cpp commands_in_full_cli.cpp ${lidarloc_command_sources})
target_include_directories(lidarloc PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(lidarloc PRIVATE ${lidarloc_command_libraries})
set_target_properties(lidarloc PROPERTIES LIDARLOC_WITHOUT_PCL ON)

add_executable(lidarloc-full full_main.cpp cmd_demo.cpp cmd_render.cpp cmd_report.cpp cmd_map_eval.cpp figure_output.cpp
  sweep/summary_figures.cpp
  ${lidarloc_command_sources})
target_include_directories(lidarloc-full PRIVATE "${PROJECT_SOURCE_DIR}")
# The headless renderer first: it makes this an OSMesa process (see viz/CMakeLists.txt).
target_link_libraries(lidarloc-full PRIVATE lidarloc_viz_offscreen lidarloc_plots ${lidarloc_command_libraries})
vtk_module_autoinit(TARGETS lidarloc-full MODULES VTK::RenderingOpenGL2 VTK::RenderingContextOpenGL2
  VTK::RenderingFreeType)

# bench finds the shared data sets here unless $LIDARLOC_DATA_DIR says otherwise.
foreach(cli lidarloc lidarloc-full)
  target_compile_definitions(${cli} PRIVATE LIDARLOC_DEFAULT_DATA_DIR="${LIDARLOC_SHARED_DATA_DIR}")
endforeach()

find_package(Threads REQUIRED)
add_subdirectory(viewer)
# `lidarloc view` runs the viewer beside it; demo, render, report and the PCL methods
# run lidarloc-full.
add_dependencies(lidarloc lidarloc-view lidarloc-full)
