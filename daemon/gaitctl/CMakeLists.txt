# gaitctl: the client and offline tool. Each subcommand is a cmd_<name>.cpp listed in commands.cpp;
# the sources are globbed so a new subcommand file joins by appearing here.
include(GNUInstallDirs)
file(GLOB gaitctl_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM gaitctl_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(gaitctl_commands STATIC ${gaitctl_sources})
# Not gaitd_daemon: gaitctl is a client of the socket protocol (proto/cpp/gaitd_client.hpp) and shares
# only the configuration, the offline decoding and the manuals with the service.
# spdlog as the compiled library the drivers log through: one logger registry, so the stderr logger
# gaitctl installs (commands.cpp) is the drivers' default too.
target_link_libraries(gaitctl_commands PUBLIC gaitd_config gaitd_offline gaitd_study gaitd_proto gaitd_warnings CLI11::CLI11
                                              gaitd_man spdlog::spdlog)

add_executable(gaitctl main.cpp)
target_link_libraries(gaitctl PRIVATE gaitctl_commands gaitd_warnings)
install(TARGETS gaitctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
