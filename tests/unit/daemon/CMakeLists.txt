# The service shell: configuration, command line, logging, sd_notify, server, gaitctl.
gaitd_test(test_daemon_config SOURCES config_test.cpp socket_path_test.cpp cli_test.cpp port_resolver_test.cpp
           device_manager_backoff_test.cpp LIBS gaitd_daemon LABELS unit)
# The [pipeline] setting descriptors, against gaitd_config alone (the library needs nothing of the
# service), and docs/CONFIGURATION.md's tables against them.
gaitd_test(test_config_settings SOURCES config_settings_test.cpp LIBS gaitd_config LABELS unit)
add_test(NAME test_config_doc COMMAND gaitd_config_doc --check ${PROJECT_SOURCE_DIR}/docs/CONFIGURATION.md)
set_tests_properties(test_config_doc PROPERTIES LABELS unit TIMEOUT 60)
gaitd_test(test_daemon_server SOURCES server_test.cpp LIBS gaitd_daemon LABELS unit concurrency)
gaitd_test(test_daemon_event_queue SOURCES event_queue_test.cpp LIBS gaitd_daemon LABELS unit concurrency)
gaitd_test(test_daemon_device_link SOURCES device_link_test.cpp LIBS gaitd_daemon LABELS unit)
# The real gaitd binary: socket activation, sd_notify, signals, exit codes.
gaitd_test(test_gaitd_process SOURCES gaitd_process_test.cpp LIBS gaitd_daemon LABELS system)
target_compile_definitions(test_gaitd_process PRIVATE GAITD_BINARY="$<TARGET_FILE:gaitd>")
add_dependencies(test_gaitd_process gaitd)
# gaitctl: renderings, and the real binary against a real server with a scripted backend.
gaitd_test(test_gaitctl SOURCES gaitctl_test.cpp LIBS gaitctl_commands gaitd_daemon LABELS unit concurrency)
target_compile_definitions(test_gaitctl PRIVATE GAITCTL_BINARY="$<TARGET_FILE:gaitctl>")
add_dependencies(test_gaitctl gaitctl)
# The installed units, checked by systemd's own tools (label system: needs the gaitd binary built).
add_test(NAME test_daemon_systemd_units
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_units.sh ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR})
set_tests_properties(test_daemon_systemd_units PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 120)
gaitd_add_subdirectories()
