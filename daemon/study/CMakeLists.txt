# gaitd_study: `gaitctl reproduce --paper`, the seed paper's study through the full stack
# (docs/VALIDATION.md). Only gaitctl links it; gaitd does not. The paper's tables are core's
# (core/sim/paper_tables.hpp), the same the paper scenario's strokes come from.
# One file per responsibility: harness (the emulated devices and their runs), static_study (§4.1,
# the a·t³ fit), motion_study (§4.2, segment matching), reproduce (options, results, both studies),
# tables (Markdown, CSV), reproduction_report (HTML), command.
add_library(gaitd_study STATIC
  command.cpp
  harness.cpp
  motion_study.cpp
  reproduce.cpp
  reproduction_report.cpp
  static_study.cpp
  tables.cpp
)
target_link_libraries(gaitd_study PUBLIC gaitd_offline gaitd_core gaitd_warnings)
