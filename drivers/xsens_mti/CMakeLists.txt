# Xsens MTi family (docs/devices/xsens_mti.md): pure codec (xbus, framer, mtdata2, mtdata,
# messages), session, driver, emulator, factory.
target_sources(gaitd_drivers PRIVATE
  xbus.cpp
  mtdata2.cpp
  mtdata.cpp
  messages.cpp
  session.cpp
  driver.cpp
  emulator.cpp
  factory.cpp)
# The "xsens" component logger (STYLE.md rule 9), used on handshake paths only.
target_link_libraries(gaitd_drivers PRIVATE spdlog::spdlog)
