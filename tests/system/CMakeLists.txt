# System tests: the real gaitd and gaitctl binaries, real Unix sockets, emulated devices on real ptys
# through the real drivers (DESIGN.md §3). One folder per theme; each test runs the daemon's threads,
# so it is also labelled concurrency (CI runs those under TSan).
#
# gaitd_system_test(NAME SOURCES ... [LIBS ...] [LABELS ...] [TIMEOUT s]): a GoogleTest executable that
# knows where the gaitd and gaitctl binaries are and is rebuilt with them. LABELS default to
# `system concurrency`.
function(gaitd_system_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  if(NOT T_LABELS)
    set(T_LABELS system concurrency)
  endif()
  gaitd_test(${name} SOURCES ${T_SOURCES} LIBS gaitd_daemon ${T_LIBS} LABELS ${T_LABELS} TIMEOUT ${T_TIMEOUT})
  target_compile_definitions(${name} PRIVATE GAITD_BINARY="$<TARGET_FILE:gaitd>"
                             GAITCTL_BINARY="$<TARGET_FILE:gaitctl>" GAITD_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} gaitd gaitctl)
endfunction()

gaitd_add_subdirectories()
