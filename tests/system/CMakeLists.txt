# System tests: the real gaitd and gaitctl binaries, real Unix sockets, emulated devices on real ptys
# through the real drivers (DESIGN.md §3). One folder per theme; each test runs the daemon's threads,
# so it is also labelled concurrency (CI runs those under TSan).
#
# gaitd_system_test(NAME SOURCES ... [TIMEOUT s]): a GoogleTest executable that knows where the gaitd
# and gaitctl binaries are and is rebuilt with them.
function(gaitd_system_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  gaitd_test(${name} SOURCES ${T_SOURCES} LIBS gaitd_daemon LABELS system concurrency TIMEOUT ${T_TIMEOUT})
  target_compile_definitions(${name} PRIVATE GAITD_BINARY="$<TARGET_FILE:gaitd>"
                             GAITCTL_BINARY="$<TARGET_FILE:gaitctl>" GAITD_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} gaitd gaitctl)
endfunction()

gaitd_add_subdirectories()
