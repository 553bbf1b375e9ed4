sortflow_module(coupling
  SOURCES drag_law.cpp porosity_projection.cpp
  DEPS sortflow_core)
