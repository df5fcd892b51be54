# gaitd: the service. Everything except main.cpp goes into gaitd_daemon, which the tests and gaitctl
# link. Sources are globbed so the device manager, pipeline host, recorder and replay source join
# the library by appearing in this folder.
include(GNUInstallDirs)
file(GLOB daemon_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM daemon_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# The live view's page (web/) goes into the binary as bytes: nothing is read or fetched at run time.
set(web_files index.html app.js style.css)
list(TRANSFORM web_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/web/ OUTPUT_VARIABLE web_paths)
list(JOIN web_files "," web_list)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web
          -DFILES=${web_list} -P ${CMAKE_CURRENT_SOURCE_DIR}/web/embed.cmake
  DEPENDS ${web_paths} ${CMAKE_CURRENT_SOURCE_DIR}/web/embed.cmake
  COMMENT "Embedding the live view's page"
  VERBATIM)
add_library(gaitd_daemon STATIC ${daemon_sources} ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_link_libraries(gaitd_daemon
  PUBLIC gaitd_config gaitd_offline gaitd_core gaitd_drivers gaitd_proto gaitd_warnings Boost::headers spdlog::spdlog
         CLI11::CLI11 gaitd_man PkgConfig::libsystemd PkgConfig::libmosquitto Threads::Threads)

add_executable(gaitd main.cpp)
target_link_libraries(gaitd PRIVATE gaitd_daemon gaitd_warnings)
install(TARGETS gaitd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
