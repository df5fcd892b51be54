target_sources(gaitd_core PRIVATE segmenter.cpp)
