# The service shell: configuration, command line, logging, sd_notify, server, gaitctl.
gaitd_test(test_daemon_config SOURCES config_test.cpp socket_path_test.cpp cli_test.cpp LIBS gaitd_daemon LABELS unit)
gaitd_test(test_daemon_server SOURCES server_test.cpp LIBS gaitd_daemon LABELS unit concurrency)
gaitd_add_subdirectories()
