# unit tests of the case layer (runners, the grain scene as the runners read it)
sortflow_test(test_fluid_case LABEL unit SOURCES test_fluid_case.cpp DEPS sortflow_case_fluid)
sortflow_test(test_jet_export LABEL unit SOURCES test_jet_export.cpp DEPS sortflow_case_fluid)
