# unit tests of contact_nscd
sortflow_test(test_contact_nscd_units LABEL unit SOURCES test_contact_nscd_units.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_position_correction LABEL unit SOURCES test_position_correction.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_nscd_keys LABEL unit SOURCES test_nscd_keys.cpp DEPS sortflow_contact_nscd)
sortflow_test(test_grain_scene LABEL unit SOURCES test_grain_scene.cpp DEPS sortflow_contact_nscd)
sortflow_test(test_start_check LABEL unit SOURCES test_start_check.cpp DEPS sortflow_contact_nscd)
sortflow_test(test_general_local_solve LABEL unit SOURCES test_general_local_solve.cpp DEPS sortflow_contact_nscd)
sortflow_test(test_rigid_rotation LABEL unit SOURCES test_rigid_rotation.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_cluster_shape LABEL unit SOURCES test_cluster_shape.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_cluster_queue LABEL unit SOURCES test_cluster_queue.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_finite_obstacle_input LABEL unit SOURCES test_finite_obstacle_input.cpp
  DEPS sortflow_contact_nscd)
