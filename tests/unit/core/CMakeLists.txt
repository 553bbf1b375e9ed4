sortflow_test(test_case_file LABEL unit SOURCES test_case_file.cpp DEPS sortflow_core)
sortflow_test(test_mesh LABEL unit SOURCES test_mesh.cpp DEPS sortflow_core)
sortflow_test(test_point_locator LABEL unit SOURCES test_point_locator.cpp DEPS sortflow_core)
