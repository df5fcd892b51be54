# The service shell: configuration, command line, logging, sd_notify, server, gaitctl.
gaitd_test(test_daemon_config SOURCES config_test.cpp socket_path_test.cpp cli_test.cpp LIBS gaitd_daemon LABELS unit)
gaitd_test(test_daemon_server SOURCES server_test.cpp LIBS gaitd_daemon LABELS unit concurrency)
# The installed units, checked by systemd's own tools (label system: needs the gaitd binary built).
add_test(NAME daemon_systemd_units
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_units.sh ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR})
set_tests_properties(daemon_systemd_units PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 120)
gaitd_add_subdirectories()
