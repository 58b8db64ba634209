# lidarloc sweep's plans, cells and summary tables (the engines that run the cells live
# in app/cmd_sweep.cpp).
add_library(lidarloc_sweep STATIC
  plan.cpp
  cells.cpp)
target_link_libraries(lidarloc_sweep PUBLIC lidarloc_common nlohmann_json::nlohmann_json PRIVATE lidarloc_parameters)
