# contact_nscd: rigid grains, obstacles, contact detection and the queue-based NSCD solver.
sortflow_module(contact_nscd
  SOURCES
    contact_law.cpp grains.cpp kinematic_driver.cpp obstacles.cpp contact_detection.cpp
    queue_solver.cpp position_correction.cpp grain_system.cpp grain_fill.cpp nscd_keys.cpp
    grain_scene.cpp general_local_solve.cpp shape_keys.cpp cluster_shape.cpp
    rigid_rotation.cpp cluster_contacts.cpp cluster_stepper.cpp start_check.cpp
    nscd_checkpoint.cpp
  DEPS
    sortflow_core OpenMP::OpenMP_CXX
)
