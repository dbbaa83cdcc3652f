# bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles.
# One project builds every target:
#   cmake -S . -B build -DCMAKE_BUILD_TYPE=Release && cmake --build build -j2
cmake_minimum_required(VERSION 3.25)
project(bedsim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BEDSIM_WERROR "Treat warnings in bedsim's own code as errors" OFF)
option(BEDSIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BEDSIM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; everything instrumented)" OFF)
option(BEDSIM_BENCH "Build the benchmarks in bench/" ON)
option(BEDSIM_INTEGRATION_TESTS "Build the integration tests (label integration: real processes)" ON)
set(BEDSIM_OPENFOAM AUTO CACHE STRING "Build bedsimFoam: ON, OFF or AUTO (when the prepared OpenFOAM headers exist, see scripts/setup)")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(BedsimWarnings)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(Protobuf 3.21 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
if(BEDSIM_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Where every executable lands, so the orchestrator finds its children next to itself.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

enable_testing()
include(GoogleTest)

add_subdirectory(proto)
add_subdirectory(dem-server)
add_subdirectory(fluid-adapter)
add_subdirectory(orchestrator)
add_subdirectory(tests)
if(BEDSIM_BENCH)
  add_subdirectory(bench)
endif()
