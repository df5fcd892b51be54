gaitd_test(test_paper_fit SOURCES test_paper_fit.cpp LIBS gaitd_core LABELS unit)
gaitd_test(test_svg_report SOURCES test_svg_report.cpp LIBS gaitd_offline LABELS unit)
gaitd_test(test_reproduce_paper SOURCES test_reproduce_paper.cpp LIBS gaitd_offline LABELS unit TIMEOUT 600)
