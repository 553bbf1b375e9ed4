sortflow_module(jig SOURCES jig_metrics.cpp DEPS sortflow_core)
