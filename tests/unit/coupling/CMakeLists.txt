sortflow_test(test_drag_law LABEL unit SOURCES test_drag_law.cpp DEPS sortflow_coupling)
sortflow_test(test_porosity LABEL unit SOURCES test_porosity.cpp DEPS sortflow_coupling)
sortflow_test(test_one_way_field LABEL unit SOURCES test_one_way_field.cpp DEPS sortflow_coupling)
