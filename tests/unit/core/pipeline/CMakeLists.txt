gaitd_test(test_stream_pipeline SOURCES test_stream_pipeline.cpp LIBS gaitd_core gaitd_test_counting_new LABELS unit)
gaitd_test(test_pipeline_engine SOURCES test_pipeline_engine.cpp LIBS gaitd_core LABELS "unit;concurrency")
gaitd_test(test_engine_allocation SOURCES test_engine_allocation.cpp LIBS gaitd_core gaitd_test_counting_new LABELS "unit;concurrency")
