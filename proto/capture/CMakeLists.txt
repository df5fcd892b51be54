# Capture file format (CAPTURE.md): writer, reader, record payloads, file names.
target_sources(gaitd_proto PRIVATE format.cpp naming.cpp reader.cpp records.cpp writer.cpp)
