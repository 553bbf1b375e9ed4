# unit tests of fluid_fem
sortflow_test(test_fluid_units LABEL unit SOURCES test_fluid_units.cpp DEPS sortflow_fluid_fem)
sortflow_test(test_nozzle_exit LABEL unit SOURCES test_nozzle_exit.cpp DEPS sortflow_fluid_fem)
sortflow_test(test_turbulence_units LABEL unit SOURCES test_turbulence_units.cpp DEPS sortflow_fluid_fem)
sortflow_test(test_nitsche_wall LABEL unit SOURCES test_nitsche_wall.cpp DEPS sortflow_fluid_fem)
