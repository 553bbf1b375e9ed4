# verification tests of contact_nscd (closed forms, brute force, physics of piles and belts)
foreach(t incline rolling impacts friction_cone pile drivers)
  # TIMEOUT: the settled-pile test takes ~2 min alone, ~4 on a machine loaded twice over
  sortflow_test(test_contact_${t} LABEL verification SOURCES test_contact_${t}.cpp
    DEPS sortflow_contact_nscd TIMEOUT 900)
endforeach()
sortflow_test(test_rigid_rotation_free LABEL verification SOURCES test_rigid_rotation_free.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_cluster_contacts LABEL verification SOURCES test_cluster_contacts.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_cluster_mass_properties LABEL verification
  SOURCES test_cluster_mass_properties.cpp DEPS sortflow_contact_nscd)
sortflow_test(test_cluster_mesh_obstacles LABEL verification SOURCES test_cluster_mesh_obstacles.cpp
  DEPS sortflow_contact_nscd)
sortflow_test(test_cluster_repose LABEL verification SOURCES test_cluster_repose.cpp
  DEPS sortflow_contact_nscd TIMEOUT 900)
sortflow_test(test_finite_obstacles LABEL verification SOURCES test_finite_obstacles.cpp
  DEPS sortflow_contact_nscd)
