# CaptureFeed record reuse (the allocation-free feed of docs/PERFORMANCE.md "Offline analysis").
gaitd_test(test_capture_feed SOURCES test_capture_feed.cpp LIBS gaitd_offline LABELS unit)
