# The case layer: one folder per case kind, each with its runner (registered in
# app/registration.cpp); common/ holds what every runner writes.
sortflow_module(case_common SOURCES common/run_output.cpp common/obstacle_writer.cpp DEPS sortflow_fluid_fem sortflow_contact_nscd)
sortflow_module(case_fluid SOURCES fluid/fluid_case.cpp fluid/jet_export.cpp DEPS sortflow_case_common sortflow_coupling)
sortflow_module(case_grains SOURCES grains/grains_case.cpp DEPS sortflow_case_common sortflow_coupling)
sortflow_module(case_coupled SOURCES coupled/coupled_case.cpp DEPS sortflow_case_common sortflow_coupling)
add_subdirectory(jig)
add_subdirectory(belt_sorter)
