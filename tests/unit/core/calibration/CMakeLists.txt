gaitd_test(test_calibration SOURCES test_intrinsic.cpp test_orientation.cpp LIBS gaitd_core LABELS unit)
