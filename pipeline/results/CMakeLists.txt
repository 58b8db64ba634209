# The run folder of `lidarloc run` (RESULTS/<method>/): its file formats, written and
# read here only.
add_library(lidarloc_results STATIC frames_csv.cpp)
target_link_libraries(lidarloc_results PUBLIC lidarloc_common)
