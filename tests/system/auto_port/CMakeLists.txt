# port = "auto" end to end: the real gaitd under umockdev (an Xsens USB-serial cable in sysfs,
# backed by a pty the test drives with the Xsens emulator). Re-executes itself under the umockdev
# preload and the modem-line shim (tests/device/transport/umockdev_main.cpp); skips with 77 where
# umockdev is missing. Labelled like the transport umockdev tests (system, device), not
# concurrency: the TSan step has never been run with umockdev's preload (STYLE.md verified the
# preload with ASan only); the ASan step runs it.
pkg_check_modules(umockdev QUIET IMPORTED_TARGET umockdev-1.0)
if(NOT umockdev_FOUND OR NOT TARGET gaitd_modem_line_shim)
  add_test(NAME test_system_auto_port COMMAND sh -c "echo 'SKIP: libumockdev-dev (umockdev-1.0.pc) not found at configure time'; exit 77")
  set_tests_properties(test_system_auto_port PROPERTIES LABELS "system;device" SKIP_RETURN_CODE 77)
  return()
endif()
gaitd_system_test(test_system_auto_port SOURCES auto_port_test.cpp
                  ${PROJECT_SOURCE_DIR}/tests/device/transport/umockdev_main.cpp
                  LIBS gaitd_drivers PkgConfig::umockdev LABELS system device TIMEOUT 180)
target_compile_definitions(test_system_auto_port PRIVATE GAITD_MODEM_LINE_SHIM="$<TARGET_FILE:gaitd_modem_line_shim>"
                           GAITD_SOURCE_DIR_FOR_TESTS="${PROJECT_SOURCE_DIR}")
add_dependencies(test_system_auto_port gaitd_modem_line_shim)
