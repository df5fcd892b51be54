gaitd_test(test_segment SOURCES test_segmenter.cpp LIBS gaitd_core LABELS unit)
# Replaces global operator new to count allocations: its own executable.
gaitd_test(test_segment_alloc SOURCES test_segmenter_alloc.cpp LIBS gaitd_core gaitd_test_counting_new LABELS unit)
