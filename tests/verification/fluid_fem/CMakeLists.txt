# verification tests of fluid_fem (each prints its numbers)
sortflow_test(test_fluid_mms LABEL verification SOURCES test_fluid_mms.cpp DEPS sortflow_fluid_fem
  ARGS "[mms2d]")
add_test(NAME test_fluid_mms_3d COMMAND test_fluid_mms "[mms3d]" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(test_fluid_mms_3d PROPERTIES LABELS verification TIMEOUT 300)
# the same 3D solution with the whole boundary a wall, in both wall forms (docs/MODEL.md §1.1)
add_test(NAME test_fluid_mms_3d_wall COMMAND test_fluid_mms "[mms3d_wall]" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(test_fluid_mms_3d_wall PROPERTIES LABELS verification TIMEOUT 300)
sortflow_test(test_fluid_taylor LABEL verification SOURCES test_fluid_taylor.cpp DEPS sortflow_fluid_fem)
sortflow_test(test_fluid_flows LABEL verification SOURCES test_fluid_flows.cpp DEPS sortflow_fluid_fem)
sortflow_test(test_fluid_mass LABEL verification SOURCES test_fluid_mass.cpp DEPS sortflow_fluid_fem)

# 1 vs 2 MPI ranks: the executable runs under mpirun (the plain registration is removed)
add_executable(test_fluid_mpi test_fluid_mpi.cpp)
target_link_libraries(test_fluid_mpi PRIVATE sortflow_fluid_fem sortflow_test_main)
add_test(NAME test_fluid_mpi
  COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:test_fluid_mpi>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(test_fluid_mpi PROPERTIES LABELS verification TIMEOUT 300
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
# axisymmetric geometry and eddy viscosity (MMS, Hagen-Poiseuille, Taylor, Schlichting jet)
sortflow_test(test_fluid_axisymmetric LABEL verification SOURCES test_fluid_axisymmetric.cpp
  DEPS sortflow_fluid_fem)

# k-epsilon transport (fluid_fem/turbulence_k_epsilon.h): MMS rates, decay closed form, positivity
sortflow_test(test_k_epsilon LABEL verification SOURCES test_k_epsilon.cpp DEPS sortflow_fluid_fem
  ARGS "[ke_mms2d],[ke_mms_axi],[ke_local_dt],[ke_decay],[ke_positivity],[ke_jet]")
add_test(NAME test_k_epsilon_3d COMMAND test_k_epsilon "[ke_mms3d]" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(test_k_epsilon_3d PROPERTIES LABELS verification TIMEOUT 300)
add_executable(test_k_epsilon_mpi test_k_epsilon_mpi.cpp)
target_link_libraries(test_k_epsilon_mpi PRIVATE sortflow_fluid_fem sortflow_test_main)
add_test(NAME test_k_epsilon_mpi
  COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:test_k_epsilon_mpi>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(test_k_epsilon_mpi PROPERTIES LABELS verification TIMEOUT 300
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
# the steady round air jet of cases/examples/nozzle_jet.toml, three closures (issue 18's
# acceptance: B, potential core, momentum flux); opt-in, several minutes: ctest -L long
add_test(NAME long_nozzle_jet COMMAND ${SORTFLOW_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_nozzle_jet.py
         $<TARGET_FILE:sortflow> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/nozzle_jet)
set_tests_properties(long_nozzle_jet PROPERTIES LABELS long TIMEOUT 3600)
