# The run folder of `lidarloc run` and `slam` (RESULTS/<method>/): its tables, written and
# read here only.
add_library(lidarloc_results STATIC csv_table.cpp frames_csv.cpp loops_csv.cpp)
target_link_libraries(lidarloc_results PUBLIC lidarloc_common)
