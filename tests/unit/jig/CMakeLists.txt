sortflow_test(test_jig_metrics LABEL unit SOURCES test_jig_metrics.cpp DEPS sortflow_jig)
