sortflow_module(jig SOURCES jig_metrics.cpp jig_pile.cpp jig_case.cpp DEPS sortflow_coupling sortflow_case_common)
