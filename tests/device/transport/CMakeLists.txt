# Transport tests (DESIGN.md §3 tests/device): replay pacing and back-off with a ManualClock; the
# libserialport and libusb backends under umockdev.
gaitd_test(test_backoff SOURCES test_backoff.cpp LIBS gaitd_drivers LABELS device)
gaitd_test(test_replay_transport SOURCES test_replay_transport.cpp LIBS gaitd_drivers LABELS device)
