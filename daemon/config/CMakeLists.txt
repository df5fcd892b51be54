# gaitd_config: gaitd.toml read strictly (config.*) and the effective [pipeline] written back as TOML
# (export.*). gaitd and gaitctl link it; it takes core, proto, the drivers' registry and toml++ and
# nothing of the service (no Asio, no server, no spdlog, no device manager).
add_library(gaitd_config STATIC config.cpp export.cpp)
target_link_libraries(gaitd_config PUBLIC gaitd_core gaitd_drivers gaitd_proto gaitd_warnings tomlplusplus::tomlplusplus)
