target_sources(gaitd_drivers PRIVATE
  memory_transport.cpp
  pty_transport.cpp
)
