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
