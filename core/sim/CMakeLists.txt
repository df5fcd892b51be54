target_sources(gaitd_core PRIVATE scenario.cpp sensor_model.cpp motion.cpp spec_options.cpp strokes.cpp gait.cpp)
target_sources(gaitd_core PRIVATE paper_fit.cpp paper_tables.cpp ${CMAKE_CURRENT_BINARY_DIR}/paper_data.cpp)

# The seed paper's tables, in one place: tests/data/paper/*.csv compiled into gaitd_core, read by the
# paper scenario (scenario.cpp) and the paper study (daemon/study) through paper_tables.hpp.
set(GAITD_PAPER_DATA ${PROJECT_SOURCE_DIR}/tests/data/paper)
foreach(table TABLE2:table2_experiments TABLE5:table5_peaks TABLEA1:tableA1_static_rms_mm TABLESA2A7:tablesA2_A7_motion_rms_cm)
  string(REPLACE ":" ";" pair ${table})
  list(GET pair 0 var)
  list(GET pair 1 file)
  file(READ ${GAITD_PAPER_DATA}/${file}.csv GAITD_${var})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${GAITD_PAPER_DATA}/${file}.csv)
endforeach()
configure_file(paper_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/paper_data.cpp @ONLY)
