# Socket protocol messages (PROTOCOL.md): request parser, server-object encoders, stream globs.
target_sources(gaitd_proto PRIVATE classes.cpp encode.cpp glob.cpp json_reader.cpp json_writer.cpp request.cpp)
