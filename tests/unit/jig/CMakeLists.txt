sortflow_test(test_jig_metrics LABEL unit SOURCES test_jig_metrics.cpp DEPS sortflow_jig)
sortflow_test(test_jig_pile LABEL unit SOURCES test_jig_pile.cpp DEPS sortflow_jig)
