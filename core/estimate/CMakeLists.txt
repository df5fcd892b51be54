target_sources(gaitd_core PRIVATE
  estimators.cpp
  impact.cpp
  noise.cpp
  ofi_search.cpp
)
