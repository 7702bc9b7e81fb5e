cmake_minimum_required(VERSION 3.22)
project(tomsweep VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the planner and the trainer are the hot paths.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(TOM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TOM_BUILD_BENCH "Build the Google Benchmark programs" ON)

# Warnings on for our own targets only (LibTorch headers are noisy).
add_library(tom_warnings INTERFACE)
target_compile_options(tom_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
                       -Wnon-virtual-dtor -Wno-unused-parameter)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

# Libraries in dependency order: sim <- sps <- coordinator <- workers (tomsweep).
foreach(dir sim sps idl coordinator workers)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# A third-party reader of the DDS topics (plain C + Cyclone), built in CI.
add_subdirectory(examples)

if(TOM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(TOM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
