// The [mesh] keys of a case file, declared and read in one place for every runner:
//   mesh.file         gmsh mesh: .msh, or a .geo meshed at load time (path relative to the
//                     case file; required by the runners with a fluid, optional for grains)
//   mesh.parameters.* .geo DefineConstant overrides (name = number)
//   mesh.size_factor  gmsh Mesh.MeshSizeFactor (> 0, 1); --smoke doubles it (coarser)
#pragma once

#include <optional>

#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/mesh.h"

namespace sortflow {

/// Declare [mesh]; `required`: mesh.file must be given.
void declare_mesh_keys(CaseSchema& schema, bool required);
/// The mesh the case names; `smoke` doubles the size factor (coarser).
MeshSource mesh_source_from_case(const Case& c, bool smoke);
/// The case's mesh, or none when mesh.file is not given.
std::optional<Mesh> optional_case_mesh(const Case& c, bool smoke);

}  // namespace sortflow
