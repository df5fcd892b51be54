gaitd_test(test_xsens_pty
  SOURCES test_xsens_pty.cpp
  LIBS gaitd_drivers
  LABELS device concurrency
  TIMEOUT 120)
