# gaitd_offline: replay feeds, session hosting and offline analysis shared by gaitd --replay and gaitctl.
add_library(gaitd_offline STATIC
  analyzer.cpp
  decode.cpp
  raw_file_feed.cpp
  session_host.cpp
  simulate.cpp
)
target_link_libraries(gaitd_offline PUBLIC gaitd_drivers gaitd_proto gaitd_core gaitd_warnings nlohmann_json::nlohmann_json)
