# Protocol messages and capture format (proto/).
gaitd_test(test_proto_messages SOURCES test_request.cpp test_encode.cpp test_glob.cpp test_examples.cpp
           LIBS gaitd_proto LABELS unit)
gaitd_test(test_proto_capture SOURCES test_capture.cpp test_naming.cpp LIBS gaitd_proto LABELS unit)
