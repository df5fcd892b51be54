# Helpers shared by test executables.
add_library(gaitd_test_counting_new STATIC counting_new.cpp)
target_link_libraries(gaitd_test_counting_new PRIVATE gaitd_warnings GTest::gtest)
