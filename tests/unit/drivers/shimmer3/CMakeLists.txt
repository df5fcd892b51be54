gaitd_test(shimmer3_codec_test SOURCES codec_test.cpp LIBS gaitd_drivers LABELS unit)
gaitd_test(shimmer3_session_test SOURCES session_test.cpp LIBS gaitd_drivers LABELS unit)
gaitd_test(shimmer3_driver_test SOURCES driver_test.cpp LIBS gaitd_drivers LABELS unit)
gaitd_test(shimmer3_golden_test SOURCES golden_test.cpp LIBS gaitd_drivers LABELS unit)
# Own binary: it replaces the global operator new to count allocations.
gaitd_test(shimmer3_allocation_test SOURCES allocation_test.cpp LIBS gaitd_drivers gaitd_test_counting_new LABELS unit)
