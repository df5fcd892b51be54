gaitd_test(test_report_chromium SOURCES test_report_chromium.cpp LIBS gaitd_study LABELS system TIMEOUT 300)
# The analysis report test runs the real gaitctl (simulate, then analyze --report).
target_compile_definitions(test_report_chromium PRIVATE GAITCTL_BINARY="$<TARGET_FILE:gaitctl>")
add_dependencies(test_report_chromium gaitctl)
