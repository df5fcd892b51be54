target_sources(gaitd_drivers PRIVATE
  emulated_transport.cpp
  memory_transport.cpp
  pty_transport.cpp
)
