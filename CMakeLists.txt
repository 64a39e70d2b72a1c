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

# Ceres cost functors on Jet<double, N>: GCC's default growth limits stop inlining Eigen's
# fixed-size loops inside the big functors, leaving each Jet + and * an out-of-line call
# (a quarter of `wingbeat fit`'s profile). Raising them doubles the fit loop's speed
# (896 x 488, 180 frames, --fast: 9.7 s -> 5.1 s, identical results; benchmarks/RESULTS.md).
add_library(wingbeat_autodiff_inlining INTERFACE)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(WINGBEAT_INLINE_PARAMS --param=max-inline-insns-single=1000 --param=max-inline-insns-auto=200
      --param=inline-unit-growth=400 --param=large-function-growth=1000 --param=early-inlining-insns=100)
  target_compile_options(wingbeat_autodiff_inlining INTERFACE
    "$<$<NOT:$<CONFIG:Debug>>:${WINGBEAT_INLINE_PARAMS}>")
endif()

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
