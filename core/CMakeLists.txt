sortflow_module(core
  SOURCES
    case_schema.cpp case_file.cpp checkpoint.cpp case_mesh.cpp expression.cpp runner.cpp
    mesh.cpp mesh_gmsh.cpp point_locator.cpp output.cpp step_files.cpp progress.cpp parallel.cpp
  DEPS
    Eigen3::Eigen PkgConfig::TOMLPP PkgConfig::MUPARSER PkgConfig::HDF5 MPI::MPI_CXX gmsh::gmsh OpenMP::OpenMP_CXX
)
target_compile_definitions(sortflow_core PUBLIC SORTFLOW_VERSION="${PROJECT_VERSION}"
  SORTFLOW_SOURCE_ROOT="${PROJECT_SOURCE_DIR}" SORTFLOW_PYTHON_EXE="${SORTFLOW_PYTHON}")
