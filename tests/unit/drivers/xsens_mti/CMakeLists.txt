gaitd_test(test_xsens_codec
  SOURCES test_xbus.cpp test_mtdata2.cpp test_mtdata.cpp test_messages.cpp
  LIBS gaitd_drivers
  LABELS unit)
gaitd_test(test_xsens_session
  SOURCES test_session.cpp
  LIBS gaitd_drivers
  LABELS unit)
gaitd_test(test_xsens_driver
  SOURCES test_driver.cpp test_emulator.cpp
  LIBS gaitd_drivers
  LABELS unit)
gaitd_test(test_xsens_golden
  SOURCES test_golden.cpp
  LIBS gaitd_drivers
  LABELS unit)
# Its own executable: it replaces the global operator new to count allocations.
gaitd_test(test_xsens_no_alloc
  SOURCES test_no_alloc.cpp
  LIBS gaitd_drivers gaitd_test_counting_new
  LABELS unit)
