gaitd_test(test_calibration SOURCES test_intrinsic.cpp LIBS gaitd_core LABELS unit)
