# gaitd_config: gaitd.toml read strictly (config.*), the [pipeline] settings as one table of
# descriptors (settings.*) and the effective [pipeline] written back as TOML from it (export.*).
# gaitd and gaitctl link it; it takes core, proto, the drivers' registry and toml++ and nothing of
# the service (no Asio, no server, no spdlog, no device manager).
add_library(gaitd_config STATIC config.cpp export.cpp settings.cpp)
target_link_libraries(gaitd_config PUBLIC gaitd_core gaitd_drivers gaitd_proto gaitd_warnings tomlplusplus::tomlplusplus)

# docs/CONFIGURATION.md's [pipeline] key tables come from the descriptors: `config_doc` rewrites
# them, test_config_doc (tests/unit/daemon) fails while the committed document differs.
add_executable(gaitd_config_doc config_doc.cpp)
target_link_libraries(gaitd_config_doc PRIVATE gaitd_config gaitd_warnings)
add_custom_target(config_doc
                  COMMAND gaitd_config_doc --write ${PROJECT_SOURCE_DIR}/docs/CONFIGURATION.md
                  COMMENT "docs/CONFIGURATION.md's [pipeline] tables from daemon/config/settings.cpp" VERBATIM)
