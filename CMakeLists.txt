cmake_minimum_required(VERSION 3.20)
# C is required: PCL's config pulls VTK, whose config needs MPI's C module.
project(lidarloc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LIDARLOC_BUILD_TESTS "Build the unit tests" ON)
option(LIDARLOC_BUILD_BENCHMARKS "Build the benchmarks" ON)
# Address and undefined-behaviour sanitizers for everything built (CI runs the unit
# tests labelled 'sanitize' in such a build).
option(LIDARLOC_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# libFuzzer targets of the file readers (needs clang; tests labelled 'fuzz').
option(LIDARLOC_FUZZ "Build the libFuzzer targets (clang)" OFF)
# ASCII scans read token by token only (fast_float), without the x86-64 SSE2, AVX2 and
# AVX-512 line readers: for a CPU or a compiler they do not suit, and to test the
# portable path alone.
option(LIDARLOC_PORTABLE_LINE_READER "Build without the x86-64 line readers" OFF)

# lidarloc's own code warning-free (third-party headers come in as SYSTEM includes of
# imported targets); CI's Release build turns it on.
option(LIDARLOC_WERROR "Build with -Wall -Wextra -Wpedantic -Werror" OFF)
if(LIDARLOC_WERROR)
  # Aggregates initialised in part, the rest by their defaults (OutputPolicy{"eval"}), are
  # meant. GCC 12's flow-based warnings misfire inside Eigen and PCL code inlined into
  # ours at -O3: they stay warnings, not errors.
  add_compile_options(-Wall -Wextra -Wpedantic -Werror -Wno-missing-field-initializers
                      -Wno-error=array-bounds -Wno-error=stringop-overflow -Wno-error=maybe-uninitialized)
endif()

if(LIDARLOC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LIDARLOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LIDARLOC_FUZZ needs clang (e.g. CXX=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search filters features registration)

set(LIDARLOC_ASSETS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/assets")
set(LIDARLOC_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")

add_subdirectory(pipeline)
add_subdirectory(plots)
add_subdirectory(viz)
add_subdirectory(app)

if(LIDARLOC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(tests/benchmarks)
endif()

if(LIDARLOC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  if(LIDARLOC_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
endif()

# What each of our targets is made of and links, for the layering test
# (tests/check_layering.py): every include must be of the target itself or of one it
# links (directly, or publicly through one it links).
function(lidarloc_collect_targets dir out)
  get_property(targets DIRECTORY "${dir}" PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    lidarloc_collect_targets("${sub}" sub_targets)
    list(APPEND targets ${sub_targets})
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()
set(lidarloc_layering "{")
foreach(dir pipeline plots viz app)
  lidarloc_collect_targets("${CMAKE_CURRENT_SOURCE_DIR}/${dir}" dir_targets)
  foreach(t ${dir_targets})
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "UTILITY")
      continue()
    endif()
    get_target_property(source_dir ${t} SOURCE_DIR)
    get_target_property(sources ${t} SOURCES)
    get_target_property(links ${t} LINK_LIBRARIES)
    get_target_property(public_links ${t} INTERFACE_LINK_LIBRARIES)
    foreach(list sources links public_links)
      if(NOT ${list})
        set(${list} "")
      endif()
      string(REPLACE "\"" "" ${list} "${${list}}")
      string(REPLACE ";" "\",\"" ${list} "${${list}}")
    endforeach()
    string(APPEND lidarloc_layering "\"${t}\":{\"dir\":\"${source_dir}\",\"sources\":[\"${sources}\"],"
           "\"links\":[\"${links}\"],\"public_links\":[\"${public_links}\"]},")
  endforeach()
endforeach()
string(REGEX REPLACE ",$" "}" lidarloc_layering "${lidarloc_layering}")
file(WRITE "${PROJECT_BINARY_DIR}/layering.json" "${lidarloc_layering}\n")
