# fluid_fem: the stabilised P1–P1 VANS solver (docs/MODEL.md §1)
sortflow_module(fluid_fem
  SOURCES
    time_table.cpp vans_kernels.cpp petsc_system.cpp fluid_solver.cpp probes.cpp fluid_keys.cpp
    nozzle_exit.cpp jet_keys.cpp fluid_checkpoint.cpp
    turbulence_scalar_system.cpp turbulence_k_epsilon.cpp turbulence_keys.cpp
  DEPS
    sortflow_core PkgConfig::PETSC MPI::MPI_CXX
)
