#include "contact_nscd/grains_case.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include <omp.h>

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/nscd_keys.h"
#include "core/input_error.h"
#include "core/mesh.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/runner.h"

namespace sortflow::nscd {

namespace {

const std::vector<std::string> kAllFaces{"-x", "+x", "-y", "+y", "-z", "+z"};

void declare_grains(CaseSchema& s) {
  s.add("grains.dim").integer().range(2, 3).def_int(3).doc("dimension (2: disks, 3: spheres)");
  s.add("grains.gravity").reals().lengths({2, 3}).def("[0.0, -9.81, 0.0]").unit("m/s^2").doc("gravity");
  s.add("materials.*.density").real().positive().required().unit("kg/m^3").doc(
      "material density (unused for obstacle materials)");
  s.add("contact.*.law").string().choices(contact_laws().names()).required().doc("contact law by name");
  s.add("contact.*.materials").strings().lengths({2}).doc("the material pair (omitted: every pair not set)");
  s.add("contact.*.e").real().range(0, 1).doc("Newton restitution (law default when omitted)");
  s.add("contact.*.mu").real().range(0, 2).doc("Coulomb friction (law default when omitted)");
  s.add("contact.*.mu_r").real().range(0, 1).doc("rolling resistance (law default when omitted)");
  s.add("mesh.file").string().doc("gmsh mesh (.msh, or .geo meshed at load time) for mesh obstacles");
  s.add("mesh.parameters").table().doc(".geo DefineConstant overrides (name = value)");
  s.add("mesh.parameters.*").real().doc("a .geo parameter");
  s.add("mesh.size_factor").real().positive().def(1.0).doc("gmsh Mesh.MeshSizeFactor (x2 with --smoke)");
  s.add("obstacles.*.kind").string().choices({"mesh", "plane", "box"}).required().doc("obstacle primitive(s)");
  s.add("obstacles.*.material").string().required().doc("material ([materials.<name>])");
  s.add("obstacles.*.groups").strings().def("[]").doc("kind = mesh: mesh boundary groups");
  s.add("obstacles.*.point").reals().lengths({2, 3}).unit("m").doc("kind = plane: a point of the plane");
  s.add("obstacles.*.normal").reals().lengths({2, 3}).doc("kind = plane: normal to the grains' side");
  s.add("obstacles.*.lo").reals().lengths({2, 3}).unit("m").doc("kind = box: lower corner");
  s.add("obstacles.*.hi").reals().lengths({2, 3}).unit("m").doc("kind = box: upper corner");
  s.add("obstacles.*.faces").strings().def("[\"-x\", \"+x\", \"-y\", \"+y\", \"-z\", \"+z\"]").doc(
      "kind = box: the inner walls built");
  s.add("obstacles.*.driver").string().choices({"none", "belt", "oscillation", "translation"}).def_str("none").doc(
      "kinematic driver");
  s.add("obstacles.*.velocity").reals().lengths({2, 3}).unit("m/s").doc(
      "belt: surface velocity; translation: velocity");
  s.add("obstacles.*.frequency").real().positive().unit("Hz").doc("oscillation frequency");
  s.add("obstacles.*.amplitude").real().non_negative().unit("m").doc("oscillation amplitude");
  s.add("obstacles.*.direction").reals().lengths({2, 3}).doc("oscillation direction");
  s.add("obstacles.*.phase").real().def(0.0).unit("rad").doc("oscillation phase");
  s.add("obstacles.*.t_start").real().def(0.0).unit("s").doc("translation start");
  s.add("obstacles.*.t_end").real().def(1e300).unit("s").doc("translation end");
  s.add("fill.*.material").string().required().doc("material of the grains");
  s.add("fill.*.diameter").reals().lengths({2}).positive().required().unit("m").doc("diameters, uniform in [min, max]");
  s.add("fill.*.kind").string().choices({"lattice", "random"}).def_str("lattice").doc("jittered lattice or random addition");
  s.add("fill.*.lo").reals().lengths({2, 3}).required().unit("m").doc("lower corner of the fill box");
  s.add("fill.*.hi").reals().lengths({2, 3}).required().unit("m").doc("upper corner of the fill box");
  s.add("fill.*.spacing").real().non_negative().def(0.0).unit("m").doc("lattice spacing (0: 1.05 d_max + 2 jitter)");
  s.add("fill.*.jitter").real().non_negative().def(0.0).unit("m").doc("lattice jitter amplitude");
  s.add("fill.*.count").integer().non_negative().def_int(0).doc("number of grains (0: fill the box)");
  s.add("fill.*.velocity").reals().lengths({2, 3}).def("[0.0, 0.0, 0.0]").unit("m/s").doc("initial velocity");
  s.add("time.dt").real().positive().def(1e-3).unit("s").doc("time step (grain sub-steps inside)");
  s.add("time.end").real().positive().def(1.0).unit("s").doc("end time");
  NscdKeyDefaults nd;
  nd.slop = 0.5;
  nd.requeue = 0.2;
  nd.overlap_correction = "position";
  nd.max_pops_per_contact = 400.0;
  nd.threads = 0;
  nd.parallel_solve = "regions";
  nd.splits_and_alert = true;
  declare_nscd_keys(s, "nscd.", nd);
  s.add("output.grains").boolean().def_bool(true).doc("write grains.xdmf");
  s.add("output.contacts").boolean().def_bool(false).doc("write contacts.csv (the contact network)");
}

Vec3 vec(const std::vector<double>& v) { return Vec3(v[0], v[1], v.size() > 2 ? v[2] : 0.0); }

std::optional<Mesh> case_mesh(const Case& c, bool smoke) {
  if (!c.has("mesh.file")) return std::nullopt;
  MeshSource src;
  src.file = c.file_path("mesh.file").string();
  for (const auto& k : c.children("mesh.parameters")) src.parameters[k] = c.real("mesh.parameters." + k);
  src.size_factor = c.real("mesh.size_factor") * (smoke ? 2.0 : 1.0);
  return load_mesh(src);
}

FillSpec fill_spec(const Case& c, const std::string& name, int dim, int k) {
  const std::string p = "fill." + name + ".";
  FillSpec f;
  f.dim = dim;
  f.lo = vec(c.reals(p + "lo"));
  f.hi = vec(c.reals(p + "hi"));
  const auto d = c.reals(p + "diameter");
  f.r_min = d[0] / 2;
  f.r_max = d[1] / 2;
  f.jitter = c.real(p + "jitter");
  f.spacing = c.real(p + "spacing") > 0 ? c.real(p + "spacing") : 1.05 * d[1] + 2 * f.jitter;
  f.n_max = c.integer(p + "count");
  f.seed = static_cast<std::uint64_t>(c.integer("case.seed")) + static_cast<std::uint64_t>(k);
  return f;
}

void require(const Case& c, const std::string& key, const std::string& why) {
  if (!c.has(key)) c.fail(key, "is required " + why);
}

void check_material(const Case& c, const std::string& key) {
  const std::string m = c.string(key);
  if (!c.has("materials." + m + ".density")) {
    std::string known;
    for (const auto& n : c.children("materials")) known += (known.empty() ? "" : ", ") + n;
    c.fail(key, "names material '" + m + "', not a [materials.<name>] table (materials: " + known + ")");
  }
}

void check_grains(const Case& c) {
  const int dim = static_cast<int>(c.integer("grains.dim"));
  const std::optional<Mesh> mesh = case_mesh(c, false);
  if (mesh && mesh->dim() != dim)
    c.fail("grains.dim", "is " + std::to_string(dim) + " but the mesh is " + std::to_string(mesh->dim()) + "D");
  for (const auto& name : c.children("contact")) {
    const std::string p = "contact." + name + ".";
    if (c.has(p + "materials"))
      for (const auto& m : c.strings(p + "materials"))
        if (!c.has("materials." + m + ".density")) c.fail(p + "materials", "names '" + m + "', not a material");
    const auto params = contact_law_parameters(c.string(p + "law"));
    for (const char* k : {"e", "mu", "mu_r"})
      if (c.has(p + k) && std::find(params.begin(), params.end(), k) == params.end())
        c.fail(p + k, "is not a parameter of law '" + c.string(p + "law") + "'");
  }
  if (c.children("obstacles").empty() && c.children("fill").empty())
    c.fail("fill", "a grains case needs [fill.<name>] tables (and usually [obstacles.<name>])");
  for (const auto& name : c.children("obstacles")) {
    const std::string p = "obstacles." + name + ".";
    check_material(c, p + "material");
    const std::string kind = c.string(p + "kind");
    if (kind == "mesh") {
      if (!mesh) c.fail(p + "kind", "is 'mesh' but the case has no [mesh] file");
      const auto groups = c.strings(p + "groups");
      if (groups.empty()) c.fail(p + "groups", "must list mesh boundary groups for kind = 'mesh'");
      std::string known;
      for (const auto& g : mesh->boundary_names()) known += (known.empty() ? "" : ", ") + g;
      for (const auto& g : groups)
        if (!mesh->boundary(g)) c.fail(p + "groups", "names '" + g + "', not a physical group of the mesh (" + known + ")");
    } else if (kind == "plane") {
      require(c, p + "point", "for kind = 'plane'");
      require(c, p + "normal", "for kind = 'plane'");
      if (vec(c.reals(p + "normal")).norm() == 0) c.fail(p + "normal", "must not be zero");
    } else {
      require(c, p + "lo", "for kind = 'box'");
      require(c, p + "hi", "for kind = 'box'");
      const Vec3 lo = vec(c.reals(p + "lo")), hi = vec(c.reals(p + "hi"));
      for (int k = 0; k < dim; ++k)
        if (hi[k] <= lo[k]) c.fail(p + "hi", "must exceed lo in every direction");
      for (const auto& f : c.strings(p + "faces"))
        if (std::find(kAllFaces.begin(), kAllFaces.begin() + 2 * dim, f) == kAllFaces.begin() + 2 * dim)
          c.fail(p + "faces", "names '" + f + "'; faces are -x +x -y +y" + (dim == 3 ? " -z +z" : ""));
    }
    const std::string driver = c.string(p + "driver");
    if (driver == "belt" || driver == "translation") require(c, p + "velocity", "for driver = '" + driver + "'");
    if (driver == "oscillation") {
      require(c, p + "frequency", "for driver = 'oscillation'");
      require(c, p + "amplitude", "for driver = 'oscillation'");
      require(c, p + "direction", "for driver = 'oscillation'");
      if (vec(c.reals(p + "direction")).norm() == 0) c.fail(p + "direction", "must not be zero");
    }
    if (driver == "translation" && c.real(p + "t_end") < c.real(p + "t_start"))
      c.fail(p + "t_end", "must be at least t_start");
  }
  int k = 0;
  for (const auto& name : c.children("fill")) {
    const std::string p = "fill." + name + ".";
    check_material(c, p + "material");
    const auto d = c.reals(p + "diameter");
    if (d[0] > d[1]) c.fail(p + "diameter", "must be [min, max] with min <= max");
    const FillSpec f = fill_spec(c, name, dim, k++);
    for (int j = 0; j < dim; ++j)
      if (f.hi[j] - f.lo[j] < 2 * f.r_max) c.fail(p + "hi", "must exceed lo by a diameter in every direction");
    if (c.string(p + "kind") == "lattice" && f.spacing - 2 * f.jitter < 2 * f.r_max * (1 - 1e-12))
      c.fail(p + "spacing", "minus twice the jitter must be at least the largest diameter");
  }
}

std::unique_ptr<KinematicDriver> make_driver(const Case& c, const std::string& p) {
  const std::string d = c.string(p + "driver");
  if (d == "belt") return std::make_unique<SurfaceVelocityDriver>(vec(c.reals(p + "velocity")));
  if (d == "oscillation")
    return std::make_unique<OscillationDriver>(c.real(p + "frequency"), c.real(p + "amplitude"),
                                               vec(c.reals(p + "direction")).normalized(), c.real(p + "phase"));
  if (d == "translation")
    return std::make_unique<TranslationDriver>(vec(c.reals(p + "velocity")), c.real(p + "t_start"),
                                               c.real(p + "t_end"));
  return nullptr;
}

/// Materials, laws, obstacles and the initial grains of the case.
void build_system(const Case& c, const std::optional<Mesh>& mesh, GrainSystem& sys) {
  auto& laws = sys.laws();
  for (const auto& m : c.children("materials")) laws.add_material({m, c.real("materials." + m + ".density")});
  auto params = [&](const std::string& p) {
    LawParameters lp;
    for (const char* k : {"e", "mu", "mu_r"})
      if (c.has(p + k)) lp[k] = c.real(p + k);
    return lp;
  };
  for (const auto& name : c.children("contact")) {  // the default first, pairs override it
    const std::string p = "contact." + name + ".";
    if (!c.has(p + "materials")) laws.set_default(contact_laws().get(c.string(p + "law"))(params(p)));
  }
  for (const auto& name : c.children("contact")) {
    const std::string p = "contact." + name + ".";
    if (!c.has(p + "materials")) continue;
    const auto ab = c.strings(p + "materials");
    laws.set(ab[0], ab[1], c.string(p + "law"), params(p));
  }
  auto& obs = sys.obstacles();
  for (const auto& name : c.children("obstacles")) {
    const std::string p = "obstacles." + name + ".";
    const int g = obs.add_group(name, laws.index(c.string(p + "material")), make_driver(c, p));
    const std::string kind = c.string(p + "kind");
    if (kind == "mesh") {
      for (const auto& bg : c.strings(p + "groups")) obs.add_boundary(*mesh, *mesh->boundary(bg), g);
    } else if (kind == "plane") {
      obs.add_plane(vec(c.reals(p + "point")), vec(c.reals(p + "normal")).normalized(), g);
    } else {
      obs.add_box_container(vec(c.reals(p + "lo")), vec(c.reals(p + "hi")), c.strings(p + "faces"), g);
    }
  }
  int k = 0;
  for (const auto& name : c.children("fill")) {
    const std::string p = "fill." + name + ".";
    const FillSpec spec = fill_spec(c, name, sys.dim(), k++);
    const FilledGrains f = c.string(p + "kind") == "lattice" ? lattice_fill(spec) : random_fill(spec);
    const std::string mat = c.string(p + "material");
    const int m = laws.index(mat);
    const double rho = c.real("materials." + mat + ".density");
    const Vec3 v0 = vec(c.reals(p + "velocity"));
    for (std::size_t i = 0; i < f.x.size(); ++i) sys.grains().add(f.x[i], f.radius[i], rho, m, v0);
  }
}

NscdSettings nscd_settings(const Case& c) { return read_nscd_keys(c, "nscd.", true); }

/// Per-step scalars of the grains (heights along -gravity).
struct GrainStats {
  Vec3 v_mean = Vec3::Zero();
  double v_max = 0, kinetic = 0, low = 0, high = 0;
};

GrainStats grain_stats(const Grains& g, const Vec3& gravity) {
  GrainStats s;
  const Vec3 up = gravity.norm() > 0 ? Vec3(-gravity.normalized()) : Vec3(0, 1, 0);
  const Index n = g.size();
  if (n == 0) return s;
  s.low = 1e300;
  s.high = -1e300;
  for (Index i = 0; i < n; ++i) {
    s.v_mean += g.v[i] / n;
    s.v_max = std::max(s.v_max, g.v[i].norm());
    s.low = std::min(s.low, g.x[i].dot(up) - g.radius[i]);
    s.high = std::max(s.high, g.x[i].dot(up) + g.radius[i]);
  }
  s.kinetic = g.kinetic_energy();
  return s;
}

class GrainOutputs {
 public:
  GrainOutputs(const Case& c, const RunContext& ctx, const GrainSystem& sys) : dim_(sys.dim()) {
    if (c.boolean("output.grains")) grains_ = std::make_unique<XdmfPointWriter>(ctx.out_dir, "grains");
    if (c.boolean("output.contacts"))
      contacts_ = std::make_unique<CsvWriter>(
          ctx.out_dir / "contacts.csv",
          std::vector<std::string>{"t", "id_a", "id_b", "group", "x", "y", "z", "nx", "ny", "nz", "normal_force", "fx",
                                   "fy", "fz"});
    std::vector<std::string> cols{"step", "t", "n_grains", "rows", "contacts", "substeps", "pops", "pops_per_contact",
                                  "max_interpenetration", "splits", "warnings", "rebuilds", "kinetic_energy", "v_max",
                                  "v_mean_x", "v_mean_y", "v_mean_z", "lowest", "highest"};
    const char* fc[] = {"_Fx", "_Fy", "_Fz"};
    for (int g = 0; g < sys.obstacles().n_groups(); ++g)
      for (int k = 0; k < dim_; ++k) cols.push_back(sys.obstacles().group(g).name + fc[k]);
    csv_ = std::make_unique<CsvWriter>(ctx.out_dir / "grains.csv", cols);
  }

  void fields(const GrainSystem& sys, double t) {
    const Grains& gr = sys.grains();
    if (grains_) {
      std::vector<double> v(3 * gr.size()), w(3 * gr.size()), r(gr.size()), mat(gr.size()), id(gr.size());
      for (Index i = 0; i < gr.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
          v[3 * i + k] = gr.v[i][k];
          w[3 * i + k] = gr.w[i][k];
        }
        r[i] = gr.radius[i];
        mat[i] = gr.material[i];
        id[i] = gr.id[i];
      }
      grains_->write(t, gr.x,
                     {{"velocity", 3, v.data()},
                      {"angular_velocity", 3, w.data()},
                      {"radius", 1, r.data()},
                      {"material", 1, mat.data()},
                      {"id", 1, id.data()}});
    }
    if (contacts_)
      for (const ContactRecord& rec : sys.contact_network())
        contacts_->row({t, double(rec.id_a), double(rec.id_b), double(rec.group), rec.point.x(), rec.point.y(),
                        rec.point.z(), rec.normal.x(), rec.normal.y(), rec.normal.z(), rec.normal_force, rec.force.x(),
                        rec.force.y(), rec.force.z()});
  }

  void step(long step, double t, const StepDiagnostics& d, const GrainStats& s) {
    std::vector<double> row{double(step),       t,
                            double(d.n_grains), double(d.n_candidates),
                            double(d.n_contacts), double(d.n_substeps),
                            double(d.pops),     d.pops_per_contact,
                            d.max_interpenetration, double(d.n_splits),
                            double(d.n_warnings), double(d.n_rebuilds),
                            s.kinetic,          s.v_max,
                            s.v_mean.x(),       s.v_mean.y(),
                            s.v_mean.z(),       s.low,
                            s.high};
    for (const Vec3& f : d.group_force)
      for (int k = 0; k < dim_; ++k) row.push_back(f[k]);
    csv_->row(row);
  }

 private:
  int dim_;
  std::unique_ptr<XdmfPointWriter> grains_;
  std::unique_ptr<CsvWriter> contacts_;
  std::unique_ptr<CsvWriter> csv_;
};

int run_grains(const Case& c, const RunContext& ctx) {
  PhaseTimers timers;
  std::optional<Mesh> mesh;
  {
    auto _ = timers.scope("mesh");
    mesh = case_mesh(c, ctx.smoke);
  }
  const int dim = static_cast<int>(c.integer("grains.dim"));
  GrainSystem sys(dim, nscd_settings(c));
  {
    auto _ = timers.scope("initial grains");
    build_system(c, mesh, sys);
  }
  const Vec3 gravity = vec(c.reals("grains.gravity"));
  const double dt = c.real("time.dt");
  double t_end = c.real("time.end");
  long n_steps = static_cast<long>(std::llround(t_end / dt));
  if (ctx.smoke) n_steps = std::min(n_steps, 250L);
  const NscdSettings& ns = sys.settings();
  const int threads = ns.n_threads > 0 ? ns.n_threads : omp_get_max_threads();
  const int regions = region_count(ns, threads);
  std::string solve = "serial";
  if (ns.min_rows_parallel != std::numeric_limits<Index>::max() && regions >= 2)
    solve = std::to_string(regions) + " regions from " + std::to_string(ns.min_rows_parallel) + " rows";
  std::printf("grains: %dD, %d grains, %d materials, %d obstacle groups, dt %.2e s, %ld steps, solver %s (%s), "
              "%d thread(s)\n",
              dim, sys.grains().size(), sys.laws().n_materials(), sys.obstacles().n_groups(), dt, n_steps,
              ns.solver.c_str(), solve.c_str(), threads);
  GrainOutputs out(c, ctx, sys);
  OutputClock clock(c.real("output.interval"));
  const int log_every = ctx.log_every > 0 ? ctx.log_every : static_cast<int>(c.integer("output.log_every"));
  Progress progress(n_steps * dt, log_every, ctx.quiet);
  {
    auto _ = timers.scope("output");
    clock.due(0.0);
    out.fields(sys, 0.0);
  }
  long warnings = 0;
  GrainStats stats;
  for (long step = 1; step <= n_steps; ++step) {
    Grains& g = sys.grains();
    for (Index i = 0; i < g.size(); ++i) {
      g.force[i] = g.mass[i] * gravity;
      g.torque[i].setZero();
    }
    {
      auto _ = timers.scope("nscd step");
      sys.step(dt);
    }
    const double t = step * dt;
    const StepDiagnostics& d = sys.diagnostics();
    warnings += d.n_warnings;
    if (d.n_warnings > 0)
      std::fprintf(stderr, "\nwarning: step %ld, t = %.4f s: contact solve out of budget in %d sub-step(s)\n", step, t,
                   d.n_warnings);
    {
      auto _ = timers.scope("diagnostics");
      stats = grain_stats(g, gravity);
      out.step(step, t, d, stats);
    }
    if (clock.due(t)) {
      auto _ = timers.scope("output");
      out.fields(sys, t);
    }
    progress.update(step, t, dt,
                    {{"contacts", double(d.n_contacts)}, {"sub", double(d.n_substeps)},
                     {"pops/c", d.pops_per_contact}, {"v_max", stats.v_max}});
  }
  progress.finish(n_steps, n_steps * dt);
  std::printf("%s", timers.table(progress.elapsed()).c_str());
  std::printf(
      "grains: %d grains, t = %.4g s, mean velocity (%.4g, %.4g, %.4g) m/s, v_max %.3g m/s, "
      "kinetic energy %.3e J, lowest / highest point %.4g / %.4g m, %ld contact warnings\n",
      sys.grains().size(), n_steps * dt, stats.v_mean.x(), stats.v_mean.y(), stats.v_mean.z(),
      stats.v_max, stats.kinetic, stats.low, stats.high, warnings);
  return 0;
}

}  // namespace

void register_grains_case() {
  add_case_runner(
      "grains",
      {"dry grains and obstacles (NSCD, no fluid): piles, belts, vibrating plates (MODEL.md 2)",
       declare_grains, check_grains, run_grains});
}

}  // namespace sortflow::nscd
