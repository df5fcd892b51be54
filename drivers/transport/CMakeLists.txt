target_sources(gaitd_drivers PRIVATE
  backoff.cpp
  memory_transport.cpp
  pty_transport.cpp
  replay_transport.cpp
)
