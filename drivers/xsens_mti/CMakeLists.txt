# Xsens MTi family (docs/devices/xsens_mti.md): pure codec (xbus, framer, mtdata2, mtdata,
# messages), session, driver, emulator, factory.
target_sources(gaitd_drivers PRIVATE
  xbus.cpp
  mtdata2.cpp
  mtdata.cpp
  messages.cpp
  session.cpp)
