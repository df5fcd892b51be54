# Project-wide compile settings. Project targets link gaitd_warnings; third-party code does not.
add_library(gaitd_warnings INTERFACE)
target_compile_options(gaitd_warnings INTERFACE -Wall -Wextra -Werror -Wno-error=deprecated-declarations)
# Every project target includes from the repository root: "core/estimate/estimators.hpp".
add_library(gaitd_includes INTERFACE)
target_include_directories(gaitd_includes INTERFACE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(gaitd_warnings INTERFACE gaitd_includes)

if(GAITD_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(GAITD_SANITIZE STREQUAL "thread")
  # -Wno-tsan: GCC warns that TSan does not model atomic_thread_fence, which Boost.Asio's handler
  # invocation uses (std_fenced_block); its scheduler orders handlers with mutexes as well. gaitd's
  # own code uses no fences (core/pipeline/engine.cpp).
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  add_link_options(-fsanitize=thread)
elseif(NOT GAITD_SANITIZE STREQUAL "")
  message(FATAL_ERROR "GAITD_SANITIZE must be empty, address or thread (got '${GAITD_SANITIZE}')")
endif()
if(GAITD_BUILD_FUZZ)
  # Coverage instrumentation for all project code, so libFuzzer sees the branches of the libraries it
  # drives; only the fuzz executables link the fuzzer runtime (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

configure_file(${PROJECT_SOURCE_DIR}/cmake/version.hpp.in ${PROJECT_BINARY_DIR}/generated/gaitd_version.hpp @ONLY)

# gaitd_test(NAME SOURCES ... LIBS ... LABELS ...): one GoogleTest executable registered with CTest.
function(gaitd_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE gaitd_warnings GTest::gtest_main GTest::gmock ${T_LIBS})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT} SKIP_RETURN_CODE 77
                       ENVIRONMENT "GAITD_SOURCE_DIR=${PROJECT_SOURCE_DIR};GAITD_BINARY_DIR=${PROJECT_BINARY_DIR}")
  # The `concurrency_tests` target builds only what `ctest -L concurrency` runs (CI's TSan step).
  if("concurrency" IN_LIST T_LABELS)
    set_property(GLOBAL APPEND PROPERTY GAITD_CONCURRENCY_TESTS ${name})
  endif()
endfunction()

# Called once after every test folder is added: the aggregate targets CI builds.
function(gaitd_aggregate_targets)
  get_property(tests GLOBAL PROPERTY GAITD_CONCURRENCY_TESTS)
  # The process and system tests run the real binaries.
  add_custom_target(concurrency_tests)
  add_dependencies(concurrency_tests gaitd gaitctl ${tests})
endfunction()

# Adds every immediate subdirectory that has a CMakeLists.txt, so areas register themselves
# without a shared list to edit.
function(gaitd_add_subdirectories)
  file(GLOB children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child ${children})
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt)
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()
