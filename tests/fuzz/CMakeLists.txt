# libFuzzer targets (clang-14, preset `fuzz`): one per fuzz_*.cpp, seed corpus in corpus/<name>/.
# Every crash a fuzzer finds becomes a regression input under regressions/<name>/, replayed by the
# test_<name> test in every build (test_fuzz_capture_reader for fuzz_capture_reader.cpp, …): the same
# entry points linked into a replay driver, <name>_replay.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
# Targets above the core/drivers/proto layer name what else they link: fuzz_libs_<name>.
set(fuzz_libs_fuzz_session_host gaitd_offline)
if(GAITD_BUILD_FUZZ)
  add_custom_target(fuzzers)  # what scripts/fuzz builds
  foreach(src ${fuzz_sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${name} PRIVATE gaitd_warnings gaitd_core gaitd_drivers gaitd_proto ${fuzz_libs_${name}})
    add_dependencies(fuzzers ${name})
  endforeach()
endif()

# In every build: replay corpus + regressions through each target (label unit).
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name}_replay ${src} replay_main.cpp)
  target_link_libraries(${name}_replay PRIVATE gaitd_warnings gaitd_core gaitd_drivers gaitd_proto ${fuzz_libs_${name}})
  add_test(NAME test_${name} COMMAND ${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                                                    ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(test_${name} PROPERTIES LABELS "unit;fuzz")
endforeach()
