# gaitd: the service. Everything except main.cpp goes into gaitd_daemon, which the tests and gaitctl
# link.
include(GNUInstallDirs)
add_library(gaitd_daemon STATIC config.cpp cli_options.cpp socket_path.cpp logging.cpp notify.cpp)
target_link_libraries(gaitd_daemon
  PUBLIC gaitd_core gaitd_drivers gaitd_proto gaitd_warnings Boost::headers spdlog::spdlog
         tomlplusplus::tomlplusplus CLI11::CLI11 PkgConfig::libsystemd Threads::Threads)
