target_sources(gaitd_core PRIVATE scenario.cpp sensor_model.cpp)
target_sources(gaitd_core PRIVATE paper_fit.cpp)
