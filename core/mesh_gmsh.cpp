// load_mesh: reading .msh files and meshing .geo files through the gmsh C++ API.
#include <gmsh.h>
#include <omp.h>

#include <filesystem>
#include <mutex>
#include <set>
#include <sstream>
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

/// " (with the mesh parameters a = 1, b = 2)", or "" without parameters: a meshing error is
/// most often a bad size or dimension given in [mesh.parameters].
std::string parameter_note(const MeshSource& src) {
  if (src.parameters.empty()) return "";
  std::ostringstream os;
  os << " (with the mesh parameters";
  const char* sep = " ";
  for (const auto& [name, value] : src.parameters) {
    os << sep << name << " = " << value;
    sep = ", ";
  }
  os << ")";
  return os.str();
}

int simplex_type(int dim) {
  return dim == 1 ? 1 : dim == 2 ? 2 : 4;
}

/// Opens src.file in the session and, for a .geo, meshes it (Mesh.MeshSizeFactor =
/// src.size_factor); returns the model's dimension (2 or 3).
int open_model(const MeshSource& src, const std::string& ext) {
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
    // gmsh throws its errors as exceptions by default, but it meshes curves inside an
    // OpenMP region, out of which an exception cannot propagate (std::terminate): let it log
    // the error instead and stop on the first one here. (getLastError outlives the session:
    // a previous mesh's error would be reported again, so the session's own log is read.)
    gmsh::option::setNumber("General.AbortOnError", 0);
    gmsh::logger::start();
    std::string err;
    try {
      gmsh::model::mesh::generate(dim);
    } catch (const std::exception& e) {
      err = e.what();
    } catch (const std::string& e) {
      err = e;
    } catch (...) {
      err = "unknown error";
    }
    std::vector<std::string> log;
    gmsh::logger::get(log);
    gmsh::logger::stop();
    for (const auto& line : log)
      if (err.empty() && line.rfind("Error", 0) == 0) err = line.substr(line.find(':') + 2);
    if (!err.empty()) throw InputError("gmsh could not mesh " + src.file + ": " + err + parameter_note(src));
  }
  return dim;
}

/// The model's nodes, and the index of each gmsh node tag.
struct GmshNodes {
  std::vector<Vec3> nodes;
  std::unordered_map<std::size_t, Index> index_of_tag;
};

GmshNodes read_nodes() {
  std::vector<std::size_t> node_tags;
  std::vector<double> coords, param;
  gmsh::model::mesh::getNodes(node_tags, coords, param, -1, -1, false, false);
  GmshNodes out;
  out.nodes.resize(node_tags.size());
  for (std::size_t i = 0; i < node_tags.size(); ++i) {
    out.index_of_tag[node_tags[i]] = static_cast<Index>(i);
    out.nodes[i] = Vec3(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]);
  }
  return out;
}

/// The model's simplices of a d-dimensional mesh by physical group: the cells (of the
/// groups of dimension d, or all if there is none), the domain groups' names and, per group
/// of dimension d − 1, its facets; each as d + 1 (d) node indices.
class GmshElements {
 public:
  GmshElements(const GmshNodes& nodes, const std::string& file, int dim)
      : nodes_(nodes), file_(file), dim_(dim) {}

  void read() {
    gmsh::vectorpair groups;
    gmsh::model::getPhysicalGroups(groups);
    std::set<std::size_t> seen_cells;
    for (const auto& [gdim, tag] : groups) {
      std::string name;
      gmsh::model::getPhysicalName(gdim, tag, name);
      if (name.empty()) name = "group_" + std::to_string(tag);
      std::vector<int> entities;
      gmsh::model::getEntitiesForPhysicalGroup(gdim, tag, entities);
      if (gdim == dim_) {
        domain_groups.push_back(name);
        for (int e : entities) append(dim_, e, seen_cells, cells);
      } else if (gdim == dim_ - 1) {
        std::set<std::size_t> seen;
        for (int e : entities) append(dim_ - 1, e, seen, facets[name]);
      }
    }
    if (domain_groups.empty()) append(dim_, -1, seen_cells, cells);
    if (cells.empty())
      throw InputError("mesh " + file_ + " has no " + (dim_ == 2 ? "triangles" : "tetrahedra"));
  }

  std::vector<Index> cells;
  std::vector<std::string> domain_groups;
  std::map<std::string, std::vector<Index>> facets;

 private:
  /// Appends the node indices of the linear simplices of dimension edim of gmsh entity
  /// `entity` (-1: all) to out, each element once (`seen`: its tags so far).
  void append(int edim, int entity, std::set<std::size_t>& seen, std::vector<Index>& out) const {
    std::vector<int> types;
    std::vector<std::vector<std::size_t>> etags, ntags;
    gmsh::model::mesh::getElements(types, etags, ntags, edim, entity);
    const int want = simplex_type(edim);
    for (std::size_t t = 0; t < types.size(); ++t) {
      if (types[t] != want) {
        if (edim == dim_)
          throw InputError("mesh " + file_ + ": only linear triangles/tetrahedra are supported");
        continue;
      }
      const std::size_t nn = edim + 1;
      for (std::size_t e = 0; e < etags[t].size(); ++e) {
        if (!seen.insert(etags[t][e]).second) continue;
        for (std::size_t k = 0; k < nn; ++k)
          out.push_back(nodes_.index_of_tag.at(ntags[t][e * nn + k]));
      }
    }
  }

  const GmshNodes& nodes_;
  const std::string& file_;
  int dim_;
};

/// Keeps only the nodes the cells use, numbered in the order of first use; renumbers the
/// cells and facets to match.
std::vector<Vec3> keep_used_nodes(const std::vector<Vec3>& nodes, GmshElements& el,
                                  const std::string& file) {
  std::vector<Index> new_of(nodes.size(), -1);
  std::vector<Vec3> used;
  for (auto& c : el.cells) {
    if (new_of[c] < 0) {
      new_of[c] = static_cast<Index>(used.size());
      used.push_back(nodes[c]);
    }
    c = new_of[c];
  }
  for (auto& [name, f] : el.facets)
    for (auto& n : f) {
      if (new_of[n] < 0)
        throw InputError("mesh " + file + ": boundary group '" + name + "' is not on the domain");
      n = new_of[n];
    }
  return used;
}

}  // namespace

Mesh load_mesh(const MeshSource& src) {
  namespace fs = std::filesystem;
  if (!fs::exists(src.file)) throw InputError("mesh file not found: " + src.file);
  std::string ext = fs::path(src.file).extension().string();
  if (ext != ".msh" && ext != ".geo")
    throw InputError("mesh file must be a gmsh .msh or .geo file, got " + src.file);
  std::lock_guard<std::mutex> lock(gmsh_mutex);
  GmshSession session(src);
  const int dim = open_model(src, ext);
  const GmshNodes nodes = read_nodes();
  GmshElements el(nodes, src.file, dim);
  el.read();
  std::vector<Vec3> used = keep_used_nodes(nodes.nodes, el, src.file);
  try {
    Mesh m(dim, std::move(used), std::move(el.cells), el.facets, el.domain_groups);
    m.renumber();
    return m;
  } catch (const std::runtime_error& e) {
    throw InputError("mesh " + src.file + ": " + e.what());
  }
}

}  // namespace sortflow
