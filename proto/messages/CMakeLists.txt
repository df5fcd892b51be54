# Socket protocol messages (PROTOCOL.md): request parser, server-object encoders, stream globs.
target_sources(gaitd_proto PRIVATE classes.cpp encode.cpp glob.cpp json_reader.cpp json_writer.cpp request.cpp)
# The fuzz preset instruments only the fuzz targets themselves; without coverage feedback from the
# code under test libFuzzer is blind, so proto's sources are instrumented too.
if(GAITD_BUILD_FUZZ)
  target_compile_options(gaitd_proto PRIVATE -fsanitize=fuzzer-no-link)
endif()
