#include "core/case_mesh.h"

namespace sortflow {

void declare_mesh_keys(CaseSchema& s, bool required) {
  auto file = s.add("mesh.file").string();
  if (required) file.required();
  file.doc(required ? "gmsh mesh: .msh, or .geo meshed at load time"
                    : "gmsh mesh (.msh, or .geo meshed at load time) for mesh obstacles");
  s.add("mesh.parameters").table().doc(".geo DefineConstant overrides (name = value)");
  s.add("mesh.parameters.*").real().doc("a .geo parameter");
  s.add("mesh.size_factor").real().positive().def(1.0).doc("gmsh Mesh.MeshSizeFactor (x2 with --smoke)");
}

MeshSource mesh_source_from_case(const Case& c, bool smoke) {
  MeshSource src;
  src.file = c.file_path("mesh.file").string();
  for (const auto& k : c.children("mesh.parameters")) src.parameters[k] = c.real("mesh.parameters." + k);
  src.size_factor = c.real("mesh.size_factor") * (smoke ? 2.0 : 1.0);
  return src;
}

std::optional<Mesh> optional_case_mesh(const Case& c, bool smoke) {
  if (!c.has("mesh.file")) return std::nullopt;
  return load_mesh(mesh_source_from_case(c, smoke));
}

}  // namespace sortflow
