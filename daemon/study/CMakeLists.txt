# gaitd_study: `gaitctl reproduce --paper`, the seed paper's study through the full stack
# (docs/VALIDATION.md). Only gaitctl links it; gaitd does not.
# One file per responsibility: paper_tables (the paper's tables), harness (the emulated devices and
# their runs), static_study (§4.1, the a·t³ fit), motion_study (§4.2, segment matching), reproduce
# (options, results, both studies), tables (Markdown, CSV), reproduction_report (HTML), command.
add_library(gaitd_study STATIC
  command.cpp
  harness.cpp
  motion_study.cpp
  paper_tables.cpp
  reproduce.cpp
  reproduction_report.cpp
  static_study.cpp
  tables.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/paper_data.cpp
)
target_link_libraries(gaitd_study PUBLIC gaitd_offline gaitd_core gaitd_warnings)

# The seed paper's tables (tests/data/paper) compiled in for `gaitctl reproduce`.
set(GAITD_PAPER_DATA ${PROJECT_SOURCE_DIR}/tests/data/paper)
foreach(table TABLE2:table2_experiments TABLE5:table5_peaks TABLEA1:tableA1_static_rms_mm TABLESA2A7:tablesA2_A7_motion_rms_cm)
  string(REPLACE ":" ";" pair ${table})
  list(GET pair 0 var)
  list(GET pair 1 file)
  file(READ ${GAITD_PAPER_DATA}/${file}.csv GAITD_${var})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${GAITD_PAPER_DATA}/${file}.csv)
endforeach()
configure_file(paper_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/paper_data.cpp @ONLY)
