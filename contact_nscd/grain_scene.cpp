#include "contact_nscd/grain_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/shape_keys.h"
#include "core/input_error.h"

namespace sortflow::nscd {

Vec3 vec3(const std::vector<double>& v) { return Vec3(v[0], v[1], v.size() > 2 ? v[2] : 0.0); }

namespace {

const std::vector<std::string> kAllFaces{"-x", "+x", "-y", "+y", "-z", "+z"};

void require(const Case& c, const std::string& key, const std::string& why) {
  if (!c.has(key)) c.fail(key, "is required " + why);
}

void require_nonzero(const Case& c, const std::string& key) {
  if (vec3(c.reals(key)).norm() == 0) c.fail(key, "must not be zero");
}

// ---- kinematic drivers ------------------------------------------------------------------

void declare_velocity(CaseSchema& s, const std::string& p) {
  s.add(p + "velocity").reals().lengths({2, 3}).unit("m/s").doc(
      "belt: surface velocity; translation: velocity");
}

DriverKind belt_driver() {
  DriverKind d;
  d.doc = "a surface velocity (conveyor belt): velocity";
  d.declare = declare_velocity;
  d.check = [](const Case& c, const std::string& p) { require(c, p + "velocity", "for driver = 'belt'"); };
  d.make = [](const Case& c, const std::string& p) -> std::unique_ptr<KinematicDriver> {
    return std::make_unique<SurfaceVelocityDriver>(vec3(c.reals(p + "velocity")));
  };
  return d;
}

void declare_oscillation(CaseSchema& s, const std::string& p) {
  s.add(p + "frequency").real().positive().unit("Hz").doc("oscillation frequency");
  s.add(p + "amplitude").real().non_negative().unit("m").doc("oscillation amplitude (uniform)");
  s.add(p + "direction").reals().lengths({2, 3}).doc("oscillation direction");
  s.add(p + "phase").real().def(0.0).unit("rad").doc("oscillation phase");
  s.add(p + "corner_amplitudes").reals().lengths({4}).non_negative().unit("m").doc(
      "oscillation amplitudes [A00, A10, A01, A11] at the plate corners (replaces amplitude)");
  s.add(p + "plate_origin").reals().lengths({2, 3}).unit("m").doc("corner_amplitudes: the plate corner of A00");
  s.add(p + "plate_edge1").reals().lengths({2, 3}).unit("m").doc(
      "corner_amplitudes: edge vector from the A00 corner to the A10 corner");
  s.add(p + "plate_edge2").reals().lengths({2, 3}).unit("m").doc(
      "corner_amplitudes: edge vector from the A00 corner to the A01 corner");
}

void check_oscillation(const Case& c, const std::string& p) {
  const std::string why = "for driver = 'oscillation'";
  require(c, p + "frequency", why);
  require(c, p + "direction", why);
  require_nonzero(c, p + "direction");
  if (!c.has(p + "corner_amplitudes")) {
    require(c, p + "amplitude", why + " (or corner_amplitudes)");
    for (const char* k : {"plate_origin", "plate_edge1", "plate_edge2"})
      if (c.has(p + k)) c.fail(p + k, "goes with corner_amplitudes");
    return;
  }
  if (c.has(p + "amplitude")) c.fail(p + "amplitude", "and corner_amplitudes exclude each other");
  for (const char* k : {"plate_origin", "plate_edge1", "plate_edge2"})
    require(c, p + k, "with corner_amplitudes");
  require_nonzero(c, p + "plate_edge1");
  require_nonzero(c, p + "plate_edge2");
}

std::unique_ptr<KinematicDriver> make_oscillation(const Case& c, const std::string& p) {
  const bool corners = c.has(p + "corner_amplitudes");
  auto d = std::make_unique<OscillationDriver>(c.real(p + "frequency"), corners ? 0.0 : c.real(p + "amplitude"),
                                               vec3(c.reals(p + "direction")).normalized(), c.real(p + "phase"));
  if (corners) {
    const Vec3 e1 = vec3(c.reals(p + "plate_edge1")), e2 = vec3(c.reals(p + "plate_edge2"));
    const auto a = c.reals(p + "corner_amplitudes");
    d->set_corner_amplitudes(vec3(c.reals(p + "plate_origin")), e1, e1.norm(), e2, e2.norm(),
                             {a[0], a[1], a[2], a[3]});
  }
  return d;
}

DriverKind oscillation_driver() {
  return {"a harmonic displacement (vibrating feeder): frequency, amplitude or corner_amplitudes, direction, phase",
          declare_oscillation, check_oscillation, make_oscillation};
}

DriverKind translation_driver() {
  DriverKind d;
  d.doc = "a uniform translation between two times (lifted container): velocity, t_start, t_end";
  d.declare = [](CaseSchema& s, const std::string& p) {
    declare_velocity(s, p);
    s.add(p + "t_start").real().def(0.0).unit("s").doc("translation start");
    s.add(p + "t_end").real().def(1e300).unit("s").doc("translation end");
  };
  d.check = [](const Case& c, const std::string& p) {
    require(c, p + "velocity", "for driver = 'translation'");
    if (c.real(p + "t_end") < c.real(p + "t_start")) c.fail(p + "t_end", "must be at least t_start");
  };
  d.make = [](const Case& c, const std::string& p) -> std::unique_ptr<KinematicDriver> {
    return std::make_unique<TranslationDriver>(vec3(c.reals(p + "velocity")), c.real(p + "t_start"),
                                               c.real(p + "t_end"));
  };
  return d;
}

DriverKind rotation_driver() {
  DriverKind d;
  d.doc = "a turning surface, the geometry stays (head pulley): angular_velocity, axis_point";
  d.declare = [](CaseSchema& s, const std::string& p) {
    s.add(p + "angular_velocity").reals().lengths({3}).unit("rad/s").doc(
        "rotation: angular velocity vector (surface velocity omega x (q - axis_point))");
    s.add(p + "axis_point").reals().lengths({3}).unit("m").doc(
        "rotation: a point of the rotation axis (default: a cylinder's centre)");
  };
  d.check = [](const Case& c, const std::string& p) {
    require(c, p + "angular_velocity", "for driver = 'rotation'");
    if (!c.has(p + "axis_point") && c.string(p + "kind") != "cylinder")
      c.fail(p + "driver", "is 'rotation': axis_point is required unless kind = 'cylinder'");
  };
  d.make = [](const Case& c, const std::string& p) -> std::unique_ptr<KinematicDriver> {
    const Vec3 centre = vec3(c.reals(p + (c.has(p + "axis_point") ? "axis_point" : "centre")));
    return std::make_unique<RotationDriver>(vec3(c.reals(p + "angular_velocity")), centre);
  };
  return d;
}

// ---- scene pieces -----------------------------------------------------------------------

void declare_materials_and_laws(CaseSchema& s) {
  declare_shape_keys(s);
  s.add("materials.*.density").real().positive().required().unit("kg/m^3").doc(
      "material density (unused for obstacle materials)");
  s.add("contact.*.law").string().choices(contact_laws().names()).required().doc("contact law by name");
  s.add("contact.*.materials").strings().lengths({2}).doc("the material pair (omitted: every pair not set)");
  s.add("contact.*.e").real().range(0, 1).doc("Newton restitution (law default when omitted)");
  s.add("contact.*.mu").real().range(0, 2).doc("Coulomb friction (law default when omitted)");
  s.add("contact.*.mu_r").real().range(0, 1).doc("rolling resistance (law default when omitted)");
}

void declare_obstacles(CaseSchema& s) {
  s.add("obstacles.*.kind").string().choices({"mesh", "plane", "box", "plate", "wall", "cylinder"}).required().doc(
      "obstacle primitive(s): plate (two-sided rectangle), wall (one-sided rectangle), cylinder (finite, solid)");
  s.add("obstacles.*.material").string().required().doc("material ([materials.<name>])");
  s.add("obstacles.*.groups").strings().def("[]").doc("kind = mesh: mesh boundary groups");
  s.add("obstacles.*.point").reals().lengths({2, 3}).unit("m").doc("kind = plane: a point of the plane");
  s.add("obstacles.*.normal").reals().lengths({2, 3}).doc("kind = plane: normal to the grains' side");
  s.add("obstacles.*.lo").reals().lengths({2, 3}).unit("m").doc("kind = box: lower corner");
  s.add("obstacles.*.hi").reals().lengths({2, 3}).unit("m").doc("kind = box: upper corner");
  s.add("obstacles.*.faces").strings().def("[\"-x\", \"+x\", \"-y\", \"+y\", \"-z\", \"+z\"]").doc(
      "kind = box: the inner walls built");
  s.add("obstacles.*.corner").reals().lengths({3}).unit("m").doc("kind = plate | wall: a corner of the rectangle");
  s.add("obstacles.*.edge1").reals().lengths({3}).unit("m").doc("kind = plate | wall: edge vector from the corner");
  s.add("obstacles.*.edge2").reals().lengths({3}).unit("m").doc(
      "kind = plate | wall: second edge vector, orthogonal to edge1 (a wall pushes to the side of edge1 x edge2)");
  s.add("obstacles.*.half_thickness").real().non_negative().def(0.0).unit("m").doc(
      "kind = plate: half-thickness (rounded rim)");
  s.add("obstacles.*.centre").reals().lengths({3}).unit("m").doc("kind = cylinder: centre of the axis");
  s.add("obstacles.*.axis").reals().lengths({3}).doc("kind = cylinder: axis direction");
  s.add("obstacles.*.radius").real().positive().unit("m").doc("kind = cylinder: radius");
  s.add("obstacles.*.length").real().positive().unit("m").doc("kind = cylinder: length along the axis");
  s.add("obstacles.*.caps").boolean().def_bool(true).doc("kind = cylinder: the end disks push grains");
  s.add("obstacles.*.driver").string().choices(kinematic_drivers().names()).def_str("none").doc("kinematic driver");
  for (const auto& name : kinematic_drivers().names()) {
    const DriverKind& d = kinematic_drivers().get(name);
    if (d.declare) d.declare(s, "obstacles.*.");
  }
}

void declare_fills(CaseSchema& s) {
  s.add("fill.*.material").string().required().doc("material of the grains");
  s.add("fill.*.diameter").reals().lengths({2}).positive().unit("m").doc(
      "diameters, uniform in [min, max] (required for spheres; clusters take their shapes' size)");
  s.add("fill.*.kind").string().choices({"lattice", "random"}).def_str("lattice").doc("jittered lattice or random addition");
  s.add("fill.*.lo").reals().lengths({2, 3}).required().unit("m").doc("lower corner of the fill box");
  s.add("fill.*.hi").reals().lengths({2, 3}).required().unit("m").doc("upper corner of the fill box");
  s.add("fill.*.spacing").real().non_negative().def(0.0).unit("m").doc("lattice spacing (0: 1.05 d_max + 2 jitter)");
  s.add("fill.*.jitter").real().non_negative().def(0.0).unit("m").doc("lattice jitter amplitude");
  s.add("fill.*.count").integer().non_negative().def_int(0).doc("number of grains (0: fill the box)");
  s.add("fill.*.velocity").reals().lengths({2, 3}).def("[0.0, 0.0, 0.0]").unit("m/s").doc("initial velocity");
}

/// The fill's spec; `cluster_radius` > 0: clusters whose bounding spheres have this largest
/// radius (the diameters then come from the shapes).
FillSpec fill_spec(const Case& c, const std::string& name, int dim, int k, double cluster_radius = 0.0) {
  const std::string p = "fill." + name + ".";
  FillSpec f;
  f.dim = dim;
  f.lo = vec3(c.reals(p + "lo"));
  f.hi = vec3(c.reals(p + "hi"));
  const auto d = cluster_radius > 0 ? std::vector<double>{2 * cluster_radius, 2 * cluster_radius}
                                    : c.reals(p + "diameter");
  f.r_min = d[0] / 2;
  f.r_max = d[1] / 2;
  f.jitter = c.real(p + "jitter");
  f.spacing = c.real(p + "spacing") > 0 ? c.real(p + "spacing") : 1.05 * d[1] + 2 * f.jitter;
  f.n_max = c.integer(p + "count");
  f.seed = static_cast<std::uint64_t>(c.integer("case.seed")) + static_cast<std::uint64_t>(k);
  return f;
}

std::vector<std::string> scene_materials(const Case& c, const SceneOptions& opt) {
  std::vector<std::string> m = opt.materials.empty() ? c.children("materials") : opt.materials;
  for (const auto& i : opt.implicit_materials)
    if (std::find(m.begin(), m.end(), i) == m.end()) m.push_back(i);
  return m;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

void check_material(const Case& c, const std::string& key, const std::vector<std::string>& known) {
  const std::string m = c.string(key);
  if (std::find(known.begin(), known.end(), m) == known.end())
    c.fail(key, "names material '" + m + "', not a material of the scene (" + joined(known) + ")");
}

void check_contact_tables(const Case& c, const std::vector<std::string>& known) {
  for (const auto& name : c.children("contact")) {
    const std::string p = "contact." + name + ".";
    if (c.has(p + "materials"))
      for (const auto& m : c.strings(p + "materials"))
        if (std::find(known.begin(), known.end(), m) == known.end())
          c.fail(p + "materials", "names '" + m + "', not a material of the scene (" + joined(known) + ")");
    const auto params = contact_law_parameters(c.string(p + "law"));
    for (const char* k : {"e", "mu", "mu_r"})
      if (c.has(p + k) && std::find(params.begin(), params.end(), k) == params.end())
        c.fail(p + k, "is not a parameter of law '" + c.string(p + "law") + "'");
  }
}

void check_mesh_obstacle(const Case& c, const std::string& p, const Mesh* mesh) {
  if (!mesh) c.fail(p + "kind", "is 'mesh' but the case has no [mesh] file");
  const auto groups = c.strings(p + "groups");
  if (groups.empty()) c.fail(p + "groups", "must list mesh boundary groups for kind = 'mesh'");
  for (const auto& g : groups)
    if (!mesh->boundary(g))
      c.fail(p + "groups", "names '" + g + "', not a physical group of the mesh (" + joined(mesh->boundary_names()) + ")");
}

void check_box_obstacle(const Case& c, const std::string& p, int dim) {
  require(c, p + "lo", "for kind = 'box'");
  require(c, p + "hi", "for kind = 'box'");
  const Vec3 lo = vec3(c.reals(p + "lo")), hi = vec3(c.reals(p + "hi"));
  for (int k = 0; k < dim; ++k)
    if (hi[k] <= lo[k]) c.fail(p + "hi", "must exceed lo in every direction");
  for (const auto& f : c.strings(p + "faces"))
    if (std::find(kAllFaces.begin(), kAllFaces.begin() + 2 * dim, f) == kAllFaces.begin() + 2 * dim)
      c.fail(p + "faces", "names '" + f + "'; faces are -x +x -y +y" + (dim == 3 ? " -z +z" : ""));
}

void check_finite_obstacle(const Case& c, const std::string& p, const std::string& kind, int dim) {
  if (dim != 3) c.fail(p + "kind", "is '" + kind + "': plates, walls and cylinders are 3D obstacles");
  const std::string why = "for kind = '" + kind + "'";
  if (kind == "cylinder") {
    for (const char* k : {"centre", "axis", "radius", "length"}) require(c, p + k, why);
    require_nonzero(c, p + "axis");
    return;
  }
  for (const char* k : {"corner", "edge1", "edge2"}) require(c, p + k, why);
  require_nonzero(c, p + "edge1");
  require_nonzero(c, p + "edge2");
  const Vec3 e1 = vec3(c.reals(p + "edge1")), e2 = vec3(c.reals(p + "edge2"));
  if (std::abs(e1.dot(e2)) > 1e-9 * e1.norm() * e2.norm())
    c.fail(p + "edge2", "must be orthogonal to edge1 (a rectangle)");
  if (kind == "wall" && c.given(p + "half_thickness"))
    c.fail(p + "half_thickness", "is for kind = 'plate' (a wall has no thickness)");
}

void check_obstacles(const Case& c, const Mesh* mesh, int dim, const std::vector<std::string>& known) {
  for (const auto& name : c.children("obstacles")) {
    const std::string p = "obstacles." + name + ".";
    check_material(c, p + "material", known);
    const std::string kind = c.string(p + "kind");
    if (kind == "mesh") {
      check_mesh_obstacle(c, p, mesh);
    } else if (kind == "plane") {
      require(c, p + "point", "for kind = 'plane'");
      require(c, p + "normal", "for kind = 'plane'");
      require_nonzero(c, p + "normal");
    } else if (kind == "box") {
      check_box_obstacle(c, p, dim);
    } else {
      check_finite_obstacle(c, p, kind, dim);
    }
    const DriverKind& d = kinematic_drivers().get(c.string(p + "driver"));
    if (d.check) d.check(c, p);
  }
}

void check_fills(const Case& c, int dim, const std::vector<std::string>& known,
                 const std::vector<ClusterShape>& shapes) {
  int k = 0;
  for (const auto& name : c.children("fill")) {
    const std::string p = "fill." + name + ".";
    check_material(c, p + "material", known);
    const double rc = cluster_radius(c, c.string(p + "material"), shapes);
    if (rc > 0 && dim != 3) c.fail(p + "material", "has a shape: clusters exist in 3D only");
    if (rc == 0) {
      if (!c.has(p + "diameter")) c.fail(p + "diameter", "is required for a material of spheres");
      const auto d = c.reals(p + "diameter");
      if (d[0] > d[1]) c.fail(p + "diameter", "must be [min, max] with min <= max");
    }
    const FillSpec f = fill_spec(c, name, dim, k++, rc);
    for (int j = 0; j < dim; ++j)
      if (f.hi[j] - f.lo[j] < 2 * f.r_max) c.fail(p + "hi", "must exceed lo by a diameter in every direction");
    if (c.string(p + "kind") == "lattice" && f.spacing - 2 * f.jitter < 2 * f.r_max * (1 - 1e-12))
      c.fail(p + "spacing", "minus twice the jitter must be at least the largest diameter");
  }
}

LawParameters law_parameters(const Case& c, const std::string& p) {
  LawParameters lp;
  for (const char* k : {"e", "mu", "mu_r"})
    if (c.has(p + k)) lp[k] = c.real(p + k);
  return lp;
}

}  // namespace

/// The largest bounding radius of a material's shapes (0: a material of spheres).
double cluster_radius(const Case& c, const std::string& material, const std::vector<ClusterShape>& shapes) {
  double r = 0.0;
  for (int k : material_shapes(c, material).shape) r = std::max(r, shapes[k].bounding_radius);
  return r;
}

/// A rotation drawn uniformly (Shoemake 1992) from three uniform numbers in [0, 1).
Eigen::Quaterniond uniform_rotation(double u1, double u2, double u3) {
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1), t1 = 2 * std::numbers::pi * u2,
               t2 = 2 * std::numbers::pi * u3;
  return Eigen::Quaterniond(b * std::cos(t2), a * std::sin(t1), a * std::cos(t1), b * std::sin(t2));
}

void add_fill_grains(const Case& c, GrainSystem& sys, const FilledGrains& f, std::uint64_t seed,
                     const std::string& material, const Vec3& v0) {
  const MaterialShapes ms = material_shapes(c, material);
  const int m = sys.laws().index(material);
  const double rho = c.real("materials." + material + ".density");
  if (ms.empty()) {
    for (std::size_t i = 0; i < f.x.size(); ++i) sys.grains().add(f.x[i], f.radius[i], rho, m, v0);
    return;
  }
  // Clusters at the fill's centres (their bounding spheres do not overlap), each of a shape
  // drawn by the material's fractions, at a uniformly random orientation (seeded).
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    const int shape = ms.pick(u(rng));
    const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
    sys.add_cluster(f.x[i], uniform_rotation(u1, u2, u3), shape, rho, m, v0);
  }
}

Registry<DriverKind>& kinematic_drivers() {
  static Registry<DriverKind> r = [] {
    Registry<DriverKind> reg("kinematic driver");
    reg.add("none", DriverKind{"the obstacle does not move", nullptr, nullptr, nullptr});
    reg.add("belt", belt_driver());
    reg.add("oscillation", oscillation_driver());
    reg.add("translation", translation_driver());
    reg.add("rotation", rotation_driver());
    return reg;
  }();
  return r;
}

void declare_grain_scene(CaseSchema& s, const SceneOptions& opt) {
  declare_materials_and_laws(s);
  if (opt.obstacles) declare_obstacles(s);
  if (opt.fills) declare_fills(s);
}

void check_grain_scene(const Case& c, const Mesh* mesh, int dim, const SceneOptions& opt) {
  const std::vector<std::string> known = scene_materials(c, opt);
  for (const auto& m : known)
    if (!c.has("materials." + m + ".density") &&
        std::find(opt.implicit_materials.begin(), opt.implicit_materials.end(), m) == opt.implicit_materials.end())
      throw InputError("material '" + m + "' has no [materials." + m + "] table with a density (" +
                       c.file().string() + ")");
  check_contact_tables(c, known);
  if (opt.obstacles) check_obstacles(c, mesh, dim, known);
  check_shape_keys(c);
  const std::vector<ClusterShape> shapes = read_shapes(c);
  if (!opt.clusters)
    for (const auto& m : known)
      if (c.has("materials." + m + ".density") && !material_shapes(c, m).empty())
        c.fail(c.has("materials." + m + ".shape") ? "materials." + m + ".shape" : "materials." + m + ".shapes",
               "gives material '" + m + "' a shape: rigid clusters are not available in this case kind yet (spheres only)");
  if (opt.fills) check_fills(c, dim, known, shapes);
}

bool has_contact_tables(const Case& c) { return !c.children("contact").empty(); }

void check_law_shorthand(const Case& c, const std::vector<std::string>& shorthand) {
  if (!has_contact_tables(c)) return;
  for (const auto& k : shorthand)
    if (c.given(k))
      c.fail(k, "is a shorthand for [contact.*] tables and cannot be given with them (the law table comes from "
                "[contact." + c.children("contact").front() + "] and the other [contact.*] tables)");
}

void add_scene_materials(const Case& c, const SceneOptions& opt, ContactLawTable& laws) {
  for (const auto& m : scene_materials(c, opt))
    laws.add_material({m, c.has("materials." + m + ".density") ? c.real("materials." + m + ".density") : 1.0});
}

void add_contact_laws(const Case& c, ContactLawTable& laws) {
  for (const auto& name : c.children("contact")) {  // the default first, pairs override it
    const std::string p = "contact." + name + ".";
    if (!c.has(p + "materials")) laws.set_default(contact_laws().get(c.string(p + "law"))(law_parameters(c, p)));
  }
  for (const auto& name : c.children("contact")) {
    const std::string p = "contact." + name + ".";
    if (!c.has(p + "materials")) continue;
    const auto ab = c.strings(p + "materials");
    laws.set(ab[0], ab[1], c.string(p + "law"), law_parameters(c, p));
  }
}

void add_obstacles(const Case& c, const Mesh* mesh, GrainSystem& sys) {
  auto& obs = sys.obstacles();
  for (const auto& name : c.children("obstacles")) {
    const std::string p = "obstacles." + name + ".";
    const DriverKind& d = kinematic_drivers().get(c.string(p + "driver"));
    const int g = obs.add_group(name, sys.laws().index(c.string(p + "material")), d.make ? d.make(c, p) : nullptr);
    const std::string kind = c.string(p + "kind");
    if (kind == "mesh") {
      for (const auto& bg : c.strings(p + "groups")) obs.add_boundary(*mesh, *mesh->boundary(bg), g);
    } else if (kind == "plane") {
      obs.add_plane(vec3(c.reals(p + "point")), vec3(c.reals(p + "normal")).normalized(), g);
    } else if (kind == "box") {
      obs.add_box_container(vec3(c.reals(p + "lo")), vec3(c.reals(p + "hi")), c.strings(p + "faces"), g);
    } else if (kind == "cylinder") {
      obs.add_cylinder(vec3(c.reals(p + "centre")), vec3(c.reals(p + "axis")), c.real(p + "length"),
                       c.real(p + "radius"), c.boolean(p + "caps"), g);
    } else {
      const Vec3 o = vec3(c.reals(p + "corner")), e1 = vec3(c.reals(p + "edge1")), e2 = vec3(c.reals(p + "edge2"));
      if (kind == "plate")
        obs.add_plate(o, e1, e2, c.real(p + "half_thickness"), g);
      else
        obs.add_wall(o, e1, e2, g);
    }
  }
}

void add_fills(const Case& c, GrainSystem& sys) {
  int k = 0;
  for (const auto& name : c.children("fill")) {
    const std::string p = "fill." + name + ".";
    const std::string mat = c.string(p + "material");
    const FillSpec spec = fill_spec(c, name, sys.dim(), k++, cluster_radius(c, mat, sys.shapes()));
    const FilledGrains f = c.string(p + "kind") == "lattice" ? lattice_fill(spec) : random_fill(spec);
    add_fill_grains(c, sys, f, spec.seed, mat, vec3(c.reals(p + "velocity")));
  }
}

void build_grain_scene(const Case& c, const Mesh* mesh, const SceneOptions& opt, GrainSystem& sys) {
  if (opt.clusters)
    for (auto& shape : read_shapes(c)) sys.add_shape(std::move(shape));
  add_scene_materials(c, opt, sys.laws());
  add_contact_laws(c, sys.laws());
  if (opt.obstacles) add_obstacles(c, mesh, sys);
  if (opt.fills) add_fills(c, sys);
}

}  // namespace sortflow::nscd
