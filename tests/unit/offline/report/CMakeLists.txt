gaitd_test(test_svg_report SOURCES test_svg_report.cpp LIBS gaitd_offline LABELS unit)
