gaitd_test(test_report_chromium SOURCES test_report_chromium.cpp LIBS gaitd_offline LABELS system TIMEOUT 300)
