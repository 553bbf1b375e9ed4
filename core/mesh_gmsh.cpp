// load_mesh: reading .msh files and meshing .geo files through the gmsh C++ API.
#include <gmsh.h>
#include <omp.h>

#include <filesystem>
#include <sstream>
#include <mutex>
#include <set>
#include <unordered_map>

#include "core/input_error.h"
#include "core/mesh.h"

namespace sortflow {

namespace {

std::mutex gmsh_mutex;  // the gmsh API is a process-wide singleton

/// gmsh initialised for the scope, with -setnumber overrides on its command line. gmsh's
/// initialize sets the process's OpenMP thread count to its General.NumThreads (1): the
/// caller's count is restored when the session ends (meshing itself stays on gmsh's one
/// thread), or every run that reads a mesh would advance its grains on one core whatever
/// grains.threads says.
class GmshSession {
 public:
  explicit GmshSession(const MeshSource& src) : omp_threads_(omp_get_max_threads()) {
    std::vector<std::string> args = {"sortflow"};
    for (const auto& [name, value] : src.parameters) {
      args.push_back("-setnumber");
      args.push_back(name);
      std::ostringstream os;
      os.precision(17);
      os << value;
      args.push_back(os.str());
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    gmsh::initialize(static_cast<int>(argv.size()), argv.data(), false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.Verbosity", 2);
  }
  ~GmshSession() {
    gmsh::finalize();
    omp_set_num_threads(omp_threads_);
  }

 private:
  int omp_threads_;
};

int simplex_type(int dim) { return dim == 1 ? 1 : dim == 2 ? 2 : 4; }

}  // namespace

Mesh load_mesh(const MeshSource& src) {
  namespace fs = std::filesystem;
  if (!fs::exists(src.file)) throw InputError("mesh file not found: " + src.file);
  std::string ext = fs::path(src.file).extension().string();
  if (ext != ".msh" && ext != ".geo")
    throw InputError("mesh file must be a gmsh .msh or .geo file, got " + src.file);
  std::lock_guard<std::mutex> lock(gmsh_mutex);
  GmshSession session(src);
  try {
    gmsh::open(src.file);
  } catch (const std::exception& e) {
    throw InputError("gmsh could not read " + src.file + ": " + e.what());
  } catch (...) {
    std::string err;
    gmsh::logger::getLastError(err);
    throw InputError("gmsh could not read " + src.file + ": " + err);
  }
  int dim = gmsh::model::getDimension();
  if (dim != 2 && dim != 3) throw InputError("mesh " + src.file + " is neither 2D nor 3D");
  if (ext == ".geo") {
    gmsh::option::setNumber("Mesh.MeshSizeFactor", src.size_factor);
    try {
      gmsh::model::mesh::generate(dim);
    } catch (...) {
      std::string err;
      gmsh::logger::getLastError(err);
      throw InputError("gmsh could not mesh " + src.file + ": " + err);
    }
  }
  // Nodes.
  std::vector<std::size_t> node_tags;
  std::vector<double> coords, param;
  gmsh::model::mesh::getNodes(node_tags, coords, param, -1, -1, false, false);
  std::unordered_map<std::size_t, Index> index_of_tag;
  std::vector<Vec3> nodes(node_tags.size());
  for (std::size_t i = 0; i < node_tags.size(); ++i) {
    index_of_tag[node_tags[i]] = static_cast<Index>(i);
    nodes[i] = Vec3(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]);
  }
  auto elements_of = [&](int edim, int entity, std::set<std::size_t>& seen, std::vector<Index>& out) {
    std::vector<int> types;
    std::vector<std::vector<std::size_t>> etags, ntags;
    gmsh::model::mesh::getElements(types, etags, ntags, edim, entity);
    const int want = simplex_type(edim);
    for (std::size_t t = 0; t < types.size(); ++t) {
      if (types[t] != want) {
        if (edim == dim)
          throw InputError("mesh " + src.file + ": only linear triangles/tetrahedra are supported");
        continue;
      }
      const std::size_t nn = edim + 1;
      for (std::size_t e = 0; e < etags[t].size(); ++e) {
        if (!seen.insert(etags[t][e]).second) continue;
        for (std::size_t k = 0; k < nn; ++k) out.push_back(index_of_tag.at(ntags[t][e * nn + k]));
      }
    }
  };
  gmsh::vectorpair groups;
  gmsh::model::getPhysicalGroups(groups);
  std::vector<Index> cells;
  std::vector<std::string> domain_groups;
  std::map<std::string, std::vector<Index>> facets;
  std::set<std::size_t> seen_cells;
  for (const auto& [gdim, tag] : groups) {
    std::string name;
    gmsh::model::getPhysicalName(gdim, tag, name);
    if (name.empty()) name = "group_" + std::to_string(tag);
    std::vector<int> entities;
    gmsh::model::getEntitiesForPhysicalGroup(gdim, tag, entities);
    if (gdim == dim) {
      domain_groups.push_back(name);
      for (int e : entities) elements_of(dim, e, seen_cells, cells);
    } else if (gdim == dim - 1) {
      std::set<std::size_t> seen;
      for (int e : entities) elements_of(dim - 1, e, seen, facets[name]);
    }
  }
  if (domain_groups.empty()) elements_of(dim, -1, seen_cells, cells);
  if (cells.empty()) throw InputError("mesh " + src.file + " has no " + (dim == 2 ? "triangles" : "tetrahedra"));
  // Keep only the nodes the cells use.
  std::vector<Index> new_of(nodes.size(), -1);
  std::vector<Vec3> used;
  for (auto& c : cells) {
    if (new_of[c] < 0) {
      new_of[c] = static_cast<Index>(used.size());
      used.push_back(nodes[c]);
    }
    c = new_of[c];
  }
  for (auto& [name, f] : facets)
    for (auto& n : f) {
      if (new_of[n] < 0) throw InputError("mesh " + src.file + ": boundary group '" + name + "' is not on the domain");
      n = new_of[n];
    }
  try {
    Mesh m(dim, std::move(used), std::move(cells), facets, domain_groups);
    m.renumber();
    return m;
  } catch (const std::runtime_error& e) {
    throw InputError("mesh " + src.file + ": " + e.what());
  }
}

}  // namespace sortflow
