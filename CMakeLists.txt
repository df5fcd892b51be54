cmake_minimum_required(VERSION 3.25)
project(gaitd VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Real-time accelerometry distance estimation daemon for gait and motion labs")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

option(GAITD_BUILD_TESTS "Build the test suite" ON)
option(GAITD_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(GAITD_BUILD_FUZZ "Build libFuzzer targets (clang only)" OFF)
set(GAITD_SANITIZE "" CACHE STRING "Sanitizers: empty, address, thread")

include(GaitdCommon)      # gaitd_warnings target, sanitizer flags
include(GaitdDependencies)

add_subdirectory(core)
add_subdirectory(drivers)
add_subdirectory(proto)
add_subdirectory(daemon)
add_subdirectory(systemd)
if(GAITD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  gaitd_aggregate_targets()
endif()
