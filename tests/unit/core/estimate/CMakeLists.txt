# Estimators, numeric rules and noise model (METHODS.md). The allocation test has its own binary
# because it replaces the global operator new.
gaitd_test(test_numeric_integrate SOURCES test_integrate.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_numeric_butterworth SOURCES test_butterworth.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_numeric_rest_padded_filter SOURCES test_rest_padded_filter.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_estimate_methods SOURCES test_estimators.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_estimate_noise_weights SOURCES test_noise_weights.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_estimate_noise_monte_carlo SOURCES test_noise_monte_carlo.cpp LIBS gaitd_core LABELS unit
           TIMEOUT 1200)
gaitd_test(test_estimate_ofi_search SOURCES test_ofi_search.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_estimate_allocation SOURCES test_estimator_allocation.cpp LIBS gaitd_core gaitd_test_counting_new LABELS unit)
gaitd_test(test_estimate_impact SOURCES test_impact.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_estimate_attitude_noise SOURCES test_attitude_noise.cpp LIBS gaitd_core LABELS unit)
