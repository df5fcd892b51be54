target_sources(gaitd_core PRIVATE
  estimators.cpp
  noise.cpp
  ofi_search.cpp
)
