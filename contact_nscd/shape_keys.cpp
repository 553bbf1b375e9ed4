#include "contact_nscd/shape_keys.h"

#include <algorithm>
#include <array>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "core/input_error.h"

namespace sortflow::nscd {

int MaterialShapes::pick(double u) const {
  for (std::size_t k = 0; k + 1 < cumulative.size(); ++k)
    if (u < cumulative[k]) return shape[k];
  return shape.back();
}

namespace {

const std::vector<std::string> kKinds{"spheres", "csv", "cylinder", "plate", "fragment"};

void require(const Case& c, const std::string& key, const std::string& kind) {
  if (!c.has(key)) c.fail(key, "is required for kind = '" + kind + "'");
}

Members scaled(Members m, double s) {
  for (auto& x : m) {
    x.centre *= s;
    x.radius *= s;
  }
  return m;
}

Members shape_members(const Case& c, const std::string& p) {
  const std::string kind = c.string(p + "kind");
  const double s = c.real(p + "scale");
  if (kind == "spheres") {
    const auto v = c.reals(p + "spheres");
    std::vector<std::array<double, 4>> rows;
    for (std::size_t i = 0; i + 3 < v.size(); i += 4) rows.push_back({v[i], v[i + 1], v[i + 2], v[i + 3]});
    return scaled(members_from_table(rows), s);
  }
  if (kind == "csv") return scaled(members_from_csv(c.file_path(p + "file").string()), s);
  if (kind == "cylinder")
    return cylinder_members(s * c.real(p + "length"), s * c.real(p + "diameter"),
                            static_cast<int>(c.integer(p + "n_spheres")));
  if (kind == "plate") {
    const auto a = c.reals(p + "size");
    return plate_members(s * a[0], s * a[1], s * a[2], c.real(p + "max_spacing"));
  }
  const auto e = c.reals(p + "semi_axes");
  const double sv = s * s * s;
  return fragment_members(static_cast<std::uint64_t>(c.integer("case.seed") + c.integer(p + "seed")),
                          static_cast<int>(c.integer(p + "n_spheres")), s * Vec3(e[0], e[1], e[2]),
                          sv * c.real(p + "volume"));
}

const std::vector<std::pair<std::string, std::vector<std::string>>> kKindKeys{
    {"spheres", {"spheres"}},
    {"csv", {"file"}},
    {"cylinder", {"length", "diameter", "n_spheres"}},
    {"plate", {"size"}},
    {"fragment", {"n_spheres", "semi_axes"}}};

/// Everything a shape's members depend on, as text: the kind's keys as the case resolves them,
/// case.seed for a fragment, and for a CSV table its path, size and modification time.
std::string shape_identity(const Case& c, const std::string& p) {
  std::ostringstream os;
  os.precision(17);
  os << c.string(p + "kind");
  if (c.string(p + "kind") == "fragment") os << "|case.seed " << c.integer("case.seed");
  for (const char* k : {"length", "diameter", "max_spacing", "volume", "scale"})
    if (c.has(p + k)) os << "|" << k << " " << c.real(p + k);
  for (const char* k : {"n_spheres", "seed"})
    if (c.has(p + k)) os << "|" << k << " " << c.integer(p + k);
  for (const char* k : {"spheres", "size", "semi_axes"})
    if (c.has(p + k)) {
      os << "|" << k;
      for (double v : c.reals(p + k)) os << " " << v;
    }
  if (c.has(p + "file")) {
    const auto f = c.file_path(p + "file");
    std::error_code ec;
    os << "|file " << f.string() << " " << std::filesystem::file_size(f, ec) << " "
       << std::filesystem::last_write_time(f, ec).time_since_epoch().count();
  }
  return os.str();
}

}  // namespace

void declare_shape_keys(CaseSchema& s) {
  s.add("shapes.*.kind").string().choices(kKinds).required().doc("how the shape's member spheres are given");
  s.add("shapes.*.spheres").reals().unit("m").doc("kind = spheres: [x, y, z, r] of each member, flattened");
  s.add("shapes.*.file").string().doc("kind = csv: a file of x,y,z,r rows after a header (relative to the case)");
  s.add("shapes.*.length").real().positive().unit("m").doc("kind = cylinder: length");
  s.add("shapes.*.diameter").real().positive().unit("m").doc("kind = cylinder: diameter");
  s.add("shapes.*.n_spheres").integer().min(1).doc("kind = cylinder, fragment: number of member spheres");
  s.add("shapes.*.size").reals().lengths({3}).positive().unit("m").doc("kind = plate: [a, b, c], c the thickness");
  s.add("shapes.*.max_spacing").real().range(0.05, 1.0).def(0.5).doc(
      "kind = plate: largest centre spacing in member diameters");
  s.add("shapes.*.semi_axes").reals().lengths({3}).positive().unit("m").doc(
      "kind = fragment: semi-axes of the ellipsoid the spheres are fitted in");
  s.add("shapes.*.volume").real().non_negative().def(0.0).unit("m^3").doc(
      "kind = fragment: the union's volume after scaling (0: as fitted)");
  s.add("shapes.*.seed").integer().non_negative().def_int(0).doc("kind = fragment: seed offset from case.seed");
  s.add("shapes.*.scale").real().positive().def(1.0).doc("factor on every length of the shape (1e-3: mm)");
  s.add("materials.*.shape").string().doc("the material's grains are clusters of this [shapes.<name>]");
  s.add("materials.*.shapes").strings().doc("several shapes ([shapes.<name>]) of the material's grains");
  s.add("materials.*.shape_fractions").reals().positive().doc(
      "number fractions of `shapes` (normalised; default equal)");
}

void check_shape_keys(const Case& c) {
  const auto names = c.children("shapes");
  for (const auto& n : names) {
    const std::string p = "shapes." + n + ".";
    const std::string kind = c.string(p + "kind");
    for (const auto& [k, keys] : kKindKeys)
      if (k == kind)
        for (const auto& key : keys) require(c, p + key, kind);
    if (kind == "spheres" && (c.reals(p + "spheres").empty() || c.reals(p + "spheres").size() % 4 != 0))
      c.fail(p + "spheres", "must hold 4 numbers (x, y, z, r) per member sphere");
  }
  auto known = [&](const std::string& key, const std::string& s) {
    if (std::find(names.begin(), names.end(), s) == names.end())
      c.fail(key, "names shape '" + s + "', not a [shapes.<name>] table");
  };
  for (const auto& m : c.children("materials")) {
    const std::string p = "materials." + m + ".";
    if (c.has(p + "shape") && c.has(p + "shapes")) c.fail(p + "shapes", "and shape exclude each other");
    if (c.has(p + "shape")) known(p + "shape", c.string(p + "shape"));
    if (c.has(p + "shapes"))
      for (const auto& s : c.strings(p + "shapes")) known(p + "shapes", s);
    if (c.has(p + "shape_fractions") &&
        (!c.has(p + "shapes") || c.reals(p + "shape_fractions").size() != c.strings(p + "shapes").size()))
      c.fail(p + "shape_fractions", "needs `shapes` with as many entries");
  }
}

std::vector<ClusterShape> read_shapes(const Case& c) {
  // Built once per process: `sortflow run` checks the case (check_grain_scene, the runners'
  // checks) and then runs it, a sweep loads every variant; each reads the shapes, and a shape's
  // mass properties cost up to ~1 s (a 99-member plate). Keyed by name and identity, so a
  // changed key (a sweep variant) builds anew.
  static std::mutex mutex;
  static std::map<std::string, ClusterShape> built;
  std::vector<ClusterShape> out;
  for (const auto& n : c.children("shapes")) {
    const std::string p = "shapes." + n + ".";
    const std::string key = n + "|" + shape_identity(c, p);
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (auto it = built.find(key); it != built.end()) {
        out.push_back(it->second);
        continue;
      }
    }
    try {
      out.push_back(make_cluster_shape(n, shape_members(c, p)));
    } catch (const std::invalid_argument& e) {
      c.fail(p + "kind", std::string("gives an invalid shape: ") + e.what());
    }
    std::lock_guard<std::mutex> lock(mutex);
    built.emplace(key, out.back());
  }
  return out;
}

MaterialShapes material_shapes(const Case& c, const std::string& material) {
  const std::string p = "materials." + material + ".";
  MaterialShapes ms;
  std::vector<std::string> names;
  if (c.has(p + "shape")) names = {c.string(p + "shape")};
  if (c.has(p + "shapes")) names = c.strings(p + "shapes");
  if (names.empty()) return ms;
  const auto all = c.children("shapes");
  std::vector<double> f = c.has(p + "shape_fractions") ? c.reals(p + "shape_fractions")
                                                        : std::vector<double>(names.size(), 1.0);
  double total = 0.0;
  for (double x : f) total += x;
  double cum = 0.0;
  for (std::size_t k = 0; k < names.size(); ++k) {
    ms.shape.push_back(static_cast<int>(std::find(all.begin(), all.end(), names[k]) - all.begin()));
    cum += f[k] / total;
    ms.cumulative.push_back(k + 1 == names.size() ? 1.0 : cum);
  }
  return ms;
}

}  // namespace sortflow::nscd
