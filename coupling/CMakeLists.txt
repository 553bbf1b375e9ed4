sortflow_module(coupling
  SOURCES drag_law.cpp implicit_drag.cpp porosity_projection.cpp coupled_solver.cpp one_way_field.cpp coupling_keys.cpp coupling_checkpoint.cpp
  DEPS sortflow_core sortflow_fluid_fem sortflow_contact_nscd)
