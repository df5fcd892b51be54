# PipelineEngine::Options::producer_drain: producers run the pipelines when the engine is idle.
gaitd_test(test_engine_producer_drain SOURCES test_engine_producer_drain.cpp LIBS gaitd_core LABELS "unit;concurrency")
