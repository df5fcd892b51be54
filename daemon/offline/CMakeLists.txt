# gaitd_offline: what gaitd --replay and gaitctl's offline commands (decode, analyze, export,
# simulate) share: the feeds, the session host, the decoder, the analyzer, XDF, the analysis report,
# and the emulator → driver harness. The paper study is daemon/study/ (gaitctl only).
add_library(gaitd_offline STATIC
  analyzer.cpp
  capture_feed.cpp
  csv_feed.cpp
  decode.cpp
  html_page.cpp
  raw_file_feed.cpp
  report.cpp
  session_host.cpp
  simulate.cpp
  svg_plot.cpp
  xdf_export.cpp
  xdf_writer.cpp
)
target_link_libraries(gaitd_offline PUBLIC gaitd_drivers gaitd_proto gaitd_core gaitd_warnings nlohmann_json::nlohmann_json)
