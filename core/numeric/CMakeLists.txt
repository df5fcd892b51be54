target_sources(gaitd_core PRIVATE
  butterworth.cpp
  integrate.cpp
  rest_padded_filter.cpp
)
