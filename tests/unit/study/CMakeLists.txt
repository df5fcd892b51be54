# The paper study (daemon/study): its outputs, and the reproduction itself checked against the paper's findings.
gaitd_test(test_reproduction_report SOURCES test_reproduction_report.cpp LIBS gaitd_study LABELS unit)
gaitd_test(test_reproduce_paper SOURCES test_reproduce_paper.cpp LIBS gaitd_study LABELS unit TIMEOUT 600)
