gaitd_test(shimmer3_codec_test SOURCES codec_test.cpp LIBS gaitd_drivers LABELS unit)
gaitd_test(shimmer3_session_test SOURCES session_test.cpp LIBS gaitd_drivers LABELS unit)
gaitd_test(shimmer3_driver_test SOURCES driver_test.cpp LIBS gaitd_drivers LABELS unit)
