# Xsens MTi family (docs/devices/xsens_mti.md): pure codec (xbus, framer, mtdata2, mtdata,
# messages), session, driver, emulator, factory.
target_sources(gaitd_drivers PRIVATE
  xbus.cpp
  mtdata2.cpp
  mtdata.cpp
  messages.cpp
  hints.cpp
  session.cpp
  driver.cpp
  emulator.cpp
  factory.cpp)
# The "xsens" component logger (docs/CODING_STYLE.md, "Comments and tests"), used on handshake paths only.
target_link_libraries(gaitd_drivers PRIVATE spdlog::spdlog)
# Fuzz preset: instrument the codec and session for coverage so libFuzzer is guided through them
# (the fuzz executables alone get -fsanitize=fuzzer; tests/fuzz/fuzz_xsens_codec.cpp).
if(GAITD_BUILD_FUZZ)
  set_source_files_properties(xbus.cpp mtdata2.cpp mtdata.cpp messages.cpp session.cpp
    TARGET_DIRECTORY gaitd_drivers PROPERTIES COMPILE_OPTIONS "-fsanitize=fuzzer-no-link")
endif()
