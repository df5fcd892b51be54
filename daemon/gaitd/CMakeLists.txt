# gaitd_daemon: the service's parts as a library (tests and gaitctl link it).
include(GNUInstallDirs)
add_library(gaitd_daemon STATIC
  config.cpp cli_options.cpp socket_path.cpp logging.cpp notify.cpp
  device_link.cpp
  device_manager.cpp
)
target_link_libraries(gaitd_daemon
  PUBLIC gaitd_core gaitd_drivers gaitd_proto gaitd_warnings Boost::headers spdlog::spdlog
         tomlplusplus::tomlplusplus CLI11::CLI11 PkgConfig::libsystemd Threads::Threads)
