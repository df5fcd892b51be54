# gaitd_daemon: the service's parts as a library (tests link it), and the gaitd executable.
add_library(gaitd_daemon STATIC
  device_link.cpp
  device_manager.cpp
)
target_link_libraries(gaitd_daemon PUBLIC gaitd_drivers gaitd_proto gaitd_core gaitd_warnings spdlog::spdlog)
