# Estimators, numeric rules and noise model (METHODS.md). The allocation test has its own binary
# because it replaces the global operator new.
gaitd_test(test_numeric_integrate SOURCES test_integrate.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_numeric_butterworth SOURCES test_butterworth.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_numeric_rest_padded_filter SOURCES test_rest_padded_filter.cpp LIBS gaitd_core LABELS unit)
