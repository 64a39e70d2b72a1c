cmake_minimum_required(VERSION 3.22)
project(wingbeat VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(WINGBEAT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(WINGBEAT_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(WINGBEAT_BUILD_GUI "Build the Qt6 GUI" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d)
find_package(Ceres REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

# Warnings for our own targets only (third-party headers are included as SYSTEM).
add_library(wingbeat_warnings INTERFACE)
target_compile_options(wingbeat_warnings INTERFACE -Wall -Wextra -Wpedantic)

# core -> calib -> synth -> fitting -> solver_bridge -> app (one library per folder, one way).
add_subdirectory(core)
add_subdirectory(calib)
add_subdirectory(synth)
add_subdirectory(fitting)
add_subdirectory(solver_bridge)
add_subdirectory(app)

if(WINGBEAT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(WINGBEAT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
