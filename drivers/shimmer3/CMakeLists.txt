# Shimmer3 driver family: protocol tables, pure codec and session, SD-card file reader, driver, emulator,
# factory.
target_sources(gaitd_drivers PRIVATE protocol.cpp crc.cpp codec.cpp hints.cpp session.cpp sdlog.cpp driver.cpp emulator.cpp factory.cpp)
# The "shimmer3" component logger, used at start-up only.
target_link_libraries(gaitd_drivers PRIVATE spdlog::spdlog)
