target_sources(gaitd_core PRIVATE intrinsic.cpp orientation.cpp)
