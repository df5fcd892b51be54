# Google Benchmark programs: one per bench_*.cpp. Results go to docs/PERFORMANCE.md.
if(NOT GAITD_BUILD_BENCH)
  return()
endif()
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE gaitd_warnings benchmark::benchmark_main gaitd_core gaitd_drivers gaitd_proto)
endforeach()

# Daemon and offline-analysis benchmarks (docs/PERFORMANCE.md "Offline analysis", "Daemon"): plain
# programs driven by run_daemon_bench.sh, not Google Benchmark and not CTest (they take minutes and
# start processes).
add_executable(capture_merge capture_merge.cpp)
target_link_libraries(capture_merge PRIVATE gaitd_warnings gaitd_proto nlohmann_json::nlohmann_json)
add_executable(analyze_throughput analyze_throughput.cpp)
target_link_libraries(analyze_throughput PRIVATE gaitd_warnings gaitd_offline gaitd_daemon)
add_executable(daemon_bench daemon_bench.cpp)
target_link_libraries(daemon_bench PRIVATE gaitd_warnings gaitd_daemon Threads::Threads)
# The machine's own floor under daemon_bench's fan-out to many watchers: the kernel's sends and
# wake-ups and the scheduler, with no gaitd (docs/PERFORMANCE.md).
add_executable(fanout_floor fanout_floor.cpp)
target_link_libraries(fanout_floor PRIVATE gaitd_warnings Threads::Threads)
