# The seed paper's motion experiments reproduced on simulated data through the whole chain.
gaitd_test(test_paper_reproduction SOURCES test_paper_reproduction.cpp LIBS gaitd_core LABELS unit TIMEOUT 1200)
gaitd_test(test_paper_fit SOURCES test_paper_fit.cpp LIBS gaitd_core LABELS unit)
