target_sources(gaitd_core PRIVATE
  engine.cpp
  stream_pipeline.cpp
)
