gaitd_test(shimmer3_pty_test SOURCES pty_test.cpp LIBS gaitd_drivers LABELS device concurrency TIMEOUT 240)
