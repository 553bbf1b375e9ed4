#include "cases/jig/jig_case.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "cases/common/run_output.h"
#include "cases/jig/jig_metrics.h"
#include "cases/jig/jig_pile.h"
#include "contact_nscd/grain_scene.h"
#include "contact_nscd/nscd_keys.h"
#include "contact_nscd/shape_keys.h"
#include "core/case_mesh.h"
#include "core/input_error.h"
#include "core/output.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/runner.h"
#include "coupling/coupled_solver.h"
#include "coupling/coupling_keys.h"
#include "fluid_fem/fluid_keys.h"
#include "fluid_fem/petsc_system.h"

namespace sortflow::jig {

namespace {

// ---- inflow laws (registry: jig.inflow_law) -------------------------------------------
using InflowLaw = std::function<Expression(double stroke, double period)>;
Registry<InflowLaw>& inflow_laws() {
  static Registry<InflowLaw> r = [] {
    Registry<InflowLaw> reg("jig inflow law");
    reg.add("sine", [](double h, double T) {
      std::ostringstream os;
      os.precision(17);
      os << h << "*pi/" << T << "*sin(2*pi*t/" << T << ")";
      return Expression(os.str(), "jig.inflow_law", SourcePos{"sine", 0});
    });
    return reg;
  }();
  return r;
}

const char* kFriction[] = {"light_light", "light_wall", "light_heavy", "heavy_heavy", "heavy_wall"};

/// jig.friction.*: the shorthand of five [contact.*] tables of law inelastic_coulomb.
std::vector<std::string> friction_shorthand() {
  std::vector<std::string> keys;
  for (const char* f : kFriction) keys.push_back(std::string("jig.friction.") + f);
  return keys;
}

/// The jig's grain scene: the light and heavy materials (spheres, or rigid clusters when they
/// have shapes) and the walls' ("wall"), obstacles beyond jig.obstacle_groups as
/// [obstacles.*]; the grains come from the deposited pile.
nscd::SceneOptions scene_options(const Case* c = nullptr) {
  nscd::SceneOptions o;
  o.fills = false;
  o.clusters = true;
  if (c) o.materials = {c->string("jig.light"), c->string("jig.heavy")};
  o.implicit_materials = {"wall"};
  return o;
}

void declare_jig(CaseSchema& s) {
  fluid::declare_fluid_keys(s);
  s.add("time.dt").real().positive().def(2e-3).unit("s").doc("fluid time step (grains sub-step inside)");
  nscd::declare_grain_scene(s, scene_options());
  fluid::declare_probe_keys(s);
  s.add("jig.light").string().required().doc("material of the light species");
  s.add("jig.heavy").string().required().doc("material of the heavy species");
  s.add("jig.mass_light").real().positive().required().unit("kg").doc("mass of light grains");
  s.add("jig.mass_heavy").real().positive().required().unit("kg").doc("mass of heavy grains");
  s.add("jig.diameter").reals().lengths({2}).positive().def("[0.009, 0.011]").unit("m").doc(
      "grain diameters, uniform in [min, max] (species of spheres; clusters take their shapes' size)");
  s.add("jig.configuration").string().choices({"inverse", "mixed"}).def_str("inverse").doc(
      "initial bed: light below heavy, or random");
  s.add("jig.width").reals().lengths({2}).positive().def("[0.33, 0.33]").unit("m").doc(
      "tank width in x and z (must match the mesh)");
  s.add("jig.pile_dir").string().def_str("runs/piles").doc("cache of deposited piles (reused by sweeps)");
  s.add("jig.pile_friction").real().range(0, 2).def(0.5).doc("friction during the dry deposition");
  s.add("jig.pile_tol").real().positive().def(1e-5).unit("m").doc("NSCD tolerance of the deposition");
  // 0 and 1 by default: with 0.5 and 0.2 the deposit comes to rest but the quarter jig sorted
  // less in 21 cycles (docs/PERFORMANCE.md contact_pile); to be checked against the study
  s.add("jig.pile_slop").real().range(0, 0.9).def(0.0).doc("NSCD held overlap of the deposition (fraction of tol)");
  s.add("jig.pile_requeue").real().range(0.05, 1).def(1.0).doc("NSCD requeue threshold of the deposition");
  s.add("jig.pile_rest_speed").real().positive().def(0.005).unit("m/s").doc(
      "pile_rest = \"rms_speed\": the deposition stops when the RMS grain speed falls below (after 0.2 s)");
  // rms_speed by default: the energy criterion's fast settings give a looser pile than the
  // time-limited one (docs/PERFORMANCE.md, the jig's deposition)
  s.add("jig.pile_rest").string().choices({"rms_speed", "energy"}).def_str("rms_speed").doc(
      "rest criterion of the deposition: kinetic energy per grain below pile_rest_energy m g tol for "
      "pile_rest_time, or the RMS speed of earlier versions (their cached piles)");
  s.add("jig.pile_rest_energy").real().positive().def(0.01).doc(
      "at rest below this fraction of m g tol per grain (m the mean grain mass, tol = pile_tol)");
  s.add("jig.pile_rest_time").real().non_negative().def(0.1).unit("s").doc(
      "the kinetic energy must stay below the threshold this long");
  s.add("jig.pile_settle_tol").real().non_negative().def(0.0).unit("m").doc(
      "pile_rest = \"energy\": NSCD tolerance while the kinetic energy per grain exceeds m g pile_settle_tol, "
      "then pile_tol (0 or <= pile_tol: off)");
  s.add("jig.pile_max_time").real().positive().def(4.0).unit("s").doc(
      "safety stop of the deposition (a warning: the pile is not at rest)");
  s.add("jig.pile_dt").real().positive().def(2e-3).unit("s").doc("time step of the deposition");
  s.add("jig.pile_overlap_correction").string().choices({"velocity", "position"}).def_str("velocity").doc(
      "NSCD overlap correction of the deposition");
  s.add("jig.pile_parallel_solve").string().choices({"serial", "regions"}).def_str("serial").doc(
      "NSCD contact solve of the deposition: one thread, or 2 regions (from 8,192 rows; the same pile "
      "on any number of threads)");
  s.add("jig.cycles").real().positive().def(21.0).doc("number of pulsation cycles to simulate");
  s.add("jig.stroke").real().positive().def(0.07).unit("m").doc("water elevation per cycle h");
  s.add("jig.period").real().positive().def(0.776).unit("s").doc("pulsation period T");
  s.add("jig.inflow_law").string().choices({"sine", "case"}).def_str("sine").doc(
      "bottom velocity: sine (h pi/T) sin(2 pi t/T), or case: boundary.<group>.normal_velocity");
  s.add("jig.inflow_group").string().def_str("bottom").doc("physical group of the pulsed grid");
  s.add("jig.obstacle_groups").strings().def("[\"bottom\", \"walls\"]").doc(
      "mesh boundary groups the grains collide with");
  for (const char* f : kFriction)
    s.add(std::string("jig.friction.") + f).real().range(0, 2).def(0.5).doc(
        "Coulomb friction coefficient (shorthand: without [contact.*] tables)");
  s.add("jig.layers").reals().def("[0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.35]")
      .unit("m").doc("drawer edges from the bottom (6 x 2.5 cm then 4 x 5 cm)");
  s.add("jig.interior_fraction").real().range(0.05, 0.95).def(0.5).doc(
      "side of the central column Omega_int as a fraction of the width");
  s.add("jig.ratio_start").real().non_negative().def(0.0).unit("s").doc("t0 of r = mean rho_int/rho_ext");
  s.add("jig.sample_every").integer().min(1).def_int(10).doc("steps between two time-series samples");
  s.add("jig.speed_map_cells").integer().min(4).def_int(33).doc("speed-map cells per direction");
  s.add("jig.speed_map_h").real().positive().def(0.01).unit("m").doc("speed-map smoothing length");
  s.add("jig.measured_profile").string().def_str("").doc("CSV (height, x_L) for the Pearson correlation");
  coupling::declare_coupling_keys(s, false);
  // The jig's validation ran with a coarser tolerance (docs/PERFORMANCE.md, jig) on all cores.
  nscd::NscdKeyDefaults nd = nscd::NscdKeyDefaults::immersed();
  nd.tol = 1e-5;
  nd.threads = 0;
  nscd::declare_nscd_keys(s, "grains.", nd);
  s.add("output.fluid").boolean().def_bool(true).doc("write fluid.xdmf");
  s.add("output.grains").boolean().def_bool(true).doc("write grains.xdmf");
}

void check_jig(const Case& c) {
  const Mesh mesh = load_mesh(mesh_source_from_case(c, false));
  fluid::check_fluid_boundaries(c, mesh);
  fluid::refuse_fluid_options(c, "jig", false, false);
  for (const char* k : {"jig.light", "jig.heavy"})
    if (!c.has("materials." + c.string(k) + ".density")) c.fail(k, "names no [materials.<name>] table");
  if (c.string("jig.light") == c.string("jig.heavy")) c.fail("jig.heavy", "must differ from jig.light");
  nscd::check_grain_scene(c, &mesh, 3, scene_options(&c));
  nscd::check_law_shorthand(c, friction_shorthand());
  const std::string g = c.string("jig.inflow_group");
  if (!mesh.boundary(g)) c.fail("jig.inflow_group", "is not a physical group of the mesh");
  if (c.string("boundary." + g + ".kind") != "inflow") c.fail("jig.inflow_group", "must name an inflow boundary");
  for (const auto& o : c.strings("jig.obstacle_groups"))
    if (!mesh.boundary(o)) c.fail("jig.obstacle_groups", "names '" + o + "', not a physical group of the mesh");
  const auto d = c.reals("jig.diameter");
  if (d[0] > d[1]) c.fail("jig.diameter", "must be [min, max] with min <= max");
  const auto w = c.reals("jig.width");
  const auto shapes = nscd::read_shapes(c);
  for (const char* k : {"jig.light", "jig.heavy"}) {
    const double rc = nscd::cluster_radius(c, c.string(k), shapes);
    if (2 * 1.06 * rc > std::min(w[0], w[1]))
      c.fail(k, "has shapes wider than the tank (bounding diameter " + std::to_string(2 * rc) + " m)");
  }
  const auto e = c.reals("jig.layers");
  for (std::size_t i = 1; i < e.size(); ++i)
    if (e[i] <= e[i - 1]) c.fail("jig.layers", "must increase");
  if (!c.string("jig.measured_profile").empty() && !std::filesystem::exists(c.file_path("jig.measured_profile")))
    c.fail("jig.measured_profile", "file not found");
}

PileSpec pile_spec(const Case& c) {
  PileSpec s;
  const auto w = c.reals("jig.width");
  s.width_x = w[0];
  s.width_z = w[1];
  const auto d = c.reals("jig.diameter");
  s.d_min = d[0];
  s.d_max = d[1];
  s.rho_light = c.real("materials." + c.string("jig.light") + ".density");
  s.rho_heavy = c.real("materials." + c.string("jig.heavy") + ".density");
  s.mass_light = c.real("jig.mass_light");
  s.mass_heavy = c.real("jig.mass_heavy");
  s.configuration = c.string("jig.configuration");
  s.seed = static_cast<std::uint64_t>(c.integer("case.seed"));
  s.friction = c.real("jig.pile_friction");
  s.tol = c.real("jig.pile_tol");
  s.slop = c.real("jig.pile_slop");
  s.requeue = c.real("jig.pile_requeue");
  s.rest_speed = c.real("jig.pile_rest_speed");
  s.rest = c.string("jig.pile_rest");
  s.rest_energy = c.real("jig.pile_rest_energy");
  s.rest_time = c.real("jig.pile_rest_time");
  s.settle_tol = c.real("jig.pile_settle_tol");
  s.max_time = c.real("jig.pile_max_time");
  s.dt = c.real("jig.pile_dt");
  s.overlap_correction = c.string("jig.pile_overlap_correction");
  s.regions = c.string("jig.pile_parallel_solve") == "regions";
  s.light_shapes = nscd::material_shapes(c, c.string("jig.light"));
  s.heavy_shapes = nscd::material_shapes(c, c.string("jig.heavy"));
  if (s.has_clusters()) s.shapes = nscd::read_shapes(c);
  return s;
}

/// The metrics' view of the grains: centres (of mass), velocities, species, and for a
/// cluster the volume-equivalent radius d_eq / 2, so that a grain's volume and mass in the
/// metrics (Σm/ΣV, x_L,m) are the cluster's.
GrainSnapshot snapshot(const nscd::GrainSystem& sys, double rho_light, double rho_heavy) {
  GrainSnapshot s;
  const auto& g = sys.grains();
  s.position = g.x;
  s.velocity = g.v;
  s.radius = g.radius;
  s.species.resize(g.size());
  s.density.resize(g.size());
  for (Index i = 0; i < g.size(); ++i) {
    s.species[i] = g.material[i] == 1 ? 1 : 0;
    s.density[i] = s.species[i] ? rho_heavy : rho_light;
    if (g.shape[i] >= 0) s.radius[i] = 0.5 * sys.shapes()[g.shape[i]].equivalent_diameter;
  }
  return s;
}

/// All the jig's outputs (rank 0 writes).
class JigOutputs {
 public:
  /// ck: a restart's checkpoint (the files and the accumulated metrics continued), or null.
  JigOutputs(const Case& c, const RunContext& ctx, const Mesh& mesh, bool root, const CheckpointReader* ck)
      : root_(root), dir_(ctx.out_dir), edges_(c.reals("jig.layers")), width_(c.reals("jig.width")),
        fraction_(c.real("jig.interior_fraction")), t0_(c.real("jig.ratio_start")),
        map_(width_[0], width_[1], static_cast<int>(c.integer("jig.speed_map_cells")),
             static_cast<int>(c.integer("jig.speed_map_cells")), c.real("jig.speed_map_h")) {
    if (ck) restore_state(*ck);
    if (!root_) return;
    if (c.boolean("output.fluid")) fluid_ = std::make_unique<cases::FluidFieldWriter>(dir_, mesh, ck, "out/fluid/");
    if (c.boolean("output.grains")) grains_ = std::make_unique<cases::GrainFieldWriter>(dir_, ck, "out/grains/");
    probes_ = std::make_unique<cases::ProbeWriter>(dir_, mesh, fluid::probes_from_case(c), false, ck, "out/probes/");
    layers_ = cases::csv_writer(dir_ / "layers.csv", std::vector<std::string>{
        "cycle", "t", "layer_bottom", "layer_top", "x_L", "x_L_mass", "n_L", "n_H"}, ck, "out/layers/");
    series_ = cases::csv_writer(dir_ / "jig_timeseries.csv", std::vector<std::string>{
        "t", "rho_sup", "rho_int", "rho_ext", "ratio", "ke_light", "ke_heavy", "n_grains", "contacts",
        "substeps", "newton", "ksp", "phi_min"}, ck, "out/series/");
  }

  /// Checkpoints: the files' record counts and the accumulated metrics (r's running mean, the
  /// last layers, the speed map), on every rank (root: the files too).
  void save_state(CheckpointWriter& ck, double t_end) const {
    ck.put("jig/ratio_integral", ratio_integral_);
    ck.put("jig/ratio_time", ratio_time_);
    ck.put("jig/rho_sup", rho_sup_);
    ck.put("jig/last_layers", last_layers_);
    ck.put("jig/t_end", t_end);
    map_.save_state(ck, "jig/speed_map/");
    if (!root_) return;
    if (fluid_) fluid_->save_state(ck, "out/fluid/");
    if (grains_) grains_->save_state(ck, "out/grains/");
    probes_->save_state(ck, "out/probes/");
    layers_->save_state(ck, "out/layers/");
    series_->save_state(ck, "out/series/");
  }
  /// The speed map's weights are dt / t_end: a restart to another end rescales what it holds.
  void rescale_speed_map(const CheckpointReader& ck, double t_end) { map_.scale(ck.get<double>("jig/t_end") / t_end); }

  void fields(const fluid::FluidSolver& f, const std::vector<double>& phi, const nscd::GrainSystem& g, double t) {
    if (!root_) return;
    if (fluid_) fluid_->write(f, phi, t);
    if (grains_) grains_->write(g, t);
  }

  /// probes.csv (when the case has [[probes]]): u, p, φ at the probe points every step.
  void probes(const fluid::FluidSolver& f, double t) {
    if (root_) probes_->write(f, t);
  }

  void layers(int cycle, double t, const GrainSnapshot& s, double rho_l, double rho_h) {
    last_layers_ = layer_composition(s, edges_, rho_l, rho_h);
    if (!root_) return;
    for (const auto& l : last_layers_)
      layers_->row({double(cycle), t, l.bottom, l.top, l.x_count, l.x_mass, double(l.n_light), double(l.n_heavy)});
  }

  void sample(double t, double dt_since, const GrainSnapshot& s, const coupling::CoupledReport& r) {
    rho_sup_ = upper_half_density(s);
    auto ie = interior_exterior(s, width_[0], width_[1], fraction_);
    const double ratio = ie.rho_int / ie.rho_ext;
    if (t > t0_ && std::isfinite(ratio)) {
      ratio_integral_ += ratio * dt_since;
      ratio_time_ += dt_since;
    }
    auto ke = kinetic_energy(s);
    if (!root_) return;
    series_->row({t, rho_sup_, ie.rho_int, ie.rho_ext, ratio, ke[0], ke[1], double(s.size()),
                  double(r.grains.n_contacts), double(r.grains.n_substeps), double(r.fluid.newton_iterations),
                  double(r.fluid.ksp_iterations), r.min_porosity});
  }

  void speed(const GrainSnapshot& s, double weight) { map_.add(s, weight); }

  void finish(const Case& c, double wall, double cycles, std::size_t n_grains) {
    if (!root_) return;
    map_.write_csv((dir_ / "speed_map.csv").string());
    double pearson_r = std::nan("");
    if (!c.string("jig.measured_profile").empty()) {
      std::ifstream in(c.file_path("jig.measured_profile"));
      std::string line;
      std::getline(in, line);
      std::vector<double> h, x;
      while (std::getline(in, line)) {
        double a, b;
        char comma;
        std::istringstream ls(line);
        if (ls >> a >> comma >> b) {
          h.push_back(a);
          x.push_back(b);
        }
      }
      pearson_r = pearson(profile_at(last_layers_, h), x);
    }
    std::ofstream m(dir_ / "metrics.csv");
    m.precision(10);
    m << "key,value\n";
    m << "r," << (ratio_time_ > 0 ? ratio_integral_ / ratio_time_ : std::nan("")) << "\n";
    m << "rho_sup_final," << rho_sup_ << "\n";
    m << "cycles," << cycles << "\n";
    m << "grains," << n_grains << "\n";
    m << "pearson," << pearson_r << "\n";
    m << "run_wall_s," << wall << "\n";
  }
  double ratio_mean() const { return ratio_time_ > 0 ? ratio_integral_ / ratio_time_ : std::nan(""); }

 private:
  void restore_state(const CheckpointReader& ck) {
    ck.get("jig/ratio_integral", ratio_integral_);
    ck.get("jig/ratio_time", ratio_time_);
    ck.get("jig/rho_sup", rho_sup_);
    ck.get("jig/last_layers", last_layers_);
    map_.restore_state(ck, "jig/speed_map/");
  }

 public:
  double rho_sup() const { return rho_sup_; }

 private:
  bool root_;
  std::filesystem::path dir_;
  std::vector<double> edges_, width_;
  double fraction_, t0_;
  SpeedMap map_;
  std::unique_ptr<cases::FluidFieldWriter> fluid_;
  std::unique_ptr<cases::GrainFieldWriter> grains_;
  std::unique_ptr<cases::ProbeWriter> probes_;
  std::unique_ptr<CsvWriter> layers_, series_;
  std::vector<Layer> last_layers_;
  double ratio_integral_ = 0, ratio_time_ = 0, rho_sup_ = std::nan("");
};

void build_grains(const Case& c, const Mesh& mesh, const PileSpec& spec, const Pile& pile, nscd::GrainSystem& sys) {
  const double rho_l = spec.rho_light, rho_h = spec.rho_heavy;
  for (const auto& shape : spec.shapes) sys.add_shape(shape);
  auto& laws = sys.laws();
  nscd::add_scene_materials(c, scene_options(&c), laws);  // light 0, heavy 1, wall 2
  const int light = laws.index(c.string("jig.light")), heavy = laws.index(c.string("jig.heavy")),
            wall = laws.index("wall");
  if (nscd::has_contact_tables(c)) {
    nscd::add_contact_laws(c, laws);
  } else {  // the shorthand: inelastic Coulomb with five coefficients
    auto mu = [&](const char* k) { return c.real(std::string("jig.friction.") + k); };
    laws.set(light, light, nscd::PairLaw{0.0, mu("light_light"), 0.0});
    laws.set(light, wall, nscd::PairLaw{0.0, mu("light_wall"), 0.0});
    laws.set(light, heavy, nscd::PairLaw{0.0, mu("light_heavy"), 0.0});
    laws.set(heavy, heavy, nscd::PairLaw{0.0, mu("heavy_heavy"), 0.0});
    laws.set(heavy, wall, nscd::PairLaw{0.0, mu("heavy_wall"), 0.0});
  }
  for (const auto& name : c.strings("jig.obstacle_groups")) {
    const int g = sys.obstacles().add_group(name, wall);
    sys.obstacles().add_boundary(mesh, *mesh.boundary(name), g);
  }
  nscd::add_obstacles(c, &mesh, sys);
  for (std::size_t i = 0; i < pile.size(); ++i) {
    const double rho = pile.species[i] ? rho_h : rho_l;
    const int m = pile.species[i] ? heavy : light;
    if (pile.shape[i] < 0)
      sys.grains().add(pile.x[i], pile.radius[i], rho, m);
    else
      sys.add_cluster(pile.x[i], pile.q[i], pile.shape[i], rho, m);
  }
}

/// The fluid problem of the case with the jig's pulsed inflow on the grid.
fluid::FluidProblem jig_fluid_problem(const Case& c, int dim) {
  fluid::FluidProblem problem = fluid::fluid_problem_from_case(c, dim);
  if (c.string("jig.inflow_law") != "case") {
    const Expression ub = inflow_laws().get(c.string("jig.inflow_law"))(c.real("jig.stroke"), c.real("jig.period"));
    for (auto& bc : problem.boundaries)
      if (bc.group == c.string("jig.inflow_group")) bc.normal_velocity = ub;
  }
  return problem;
}

/// The mean volume of a grain of species s (m^3): the mean diameter's sphere, or the mean of
/// the species' shapes' volumes by their number fractions.
double mean_grain_volume(const PileSpec& spec, int s) {
  const nscd::MaterialShapes& ms = spec.species_shapes(s);
  if (ms.empty()) {
    const double d = 0.5 * (spec.d_min + spec.d_max);
    return M_PI * d * d * d / 6;
  }
  double v = 0, previous = 0;
  for (std::size_t k = 0; k < ms.shape.size(); ++k) {
    v += (ms.cumulative[k] - previous) * spec.shapes[ms.shape[k]].volume;
    previous = ms.cumulative[k];
  }
  return v;
}

/// Smoke runs check the case end to end, not its physics: a thin bed of at most ~300 grains
/// (both species scaled alike) so that even the full jig deposits in seconds.
void thin_smoke_bed(PileSpec& spec) {
  const double v_l = mean_grain_volume(spec, 0), v_h = mean_grain_volume(spec, 1);
  const double n = spec.mass_light / (spec.rho_light * v_l) + spec.mass_heavy / (spec.rho_heavy * v_h);
  if (n > 300) {
    spec.mass_light *= 300 / n;
    spec.mass_heavy *= 300 / n;
  }
}

/// deposition.csv: one row per step of a deposition (DepositStatus).
void write_deposition_csv(const std::filesystem::path& path, const DepositReport& rep) {
  std::ofstream out(path);
  out.precision(8);
  out << "step,t,v_rms,ke_per_grain,ke_rest,at_rest,substeps,pops,tol\n";
  for (const auto& s : rep.history)
    out << s.step << "," << s.t << "," << s.v_rms << "," << s.ke_per_grain << "," << s.ke_rest << "," << int(s.at_rest)
        << "," << s.substeps << "," << s.pops << "," << s.tol << "\n";
}

/// The initial pile: cached in jig.pile_dir (shared by the variants of a sweep), else deposited
/// (then its outcome printed, a warning if it stopped at jig.pile_max_time, deposition.csv).
Pile initial_pile(const Case& c, const RunContext& ctx, const PileSpec& spec, bool root) {
  const std::filesystem::path dir = c.string("jig.pile_dir");
  if (root && !std::filesystem::exists(dir / pile_key(spec)))
    std::printf("jig: depositing the initial pile (%s, seed %llu) into %s\n", spec.configuration.c_str(),
                static_cast<unsigned long long>(spec.seed), (dir / pile_key(spec)).c_str());
  const int every = std::max(1, static_cast<int>(std::lround(0.5 / spec.dt)));  // a line per 0.5 s
  Progress deposition(spec.max_time, every, ctx.quiet || !root);
  bool generated = false;
  DepositReport rep;
  Pile pile = cached_pile(dir, spec, &generated, [&](const DepositStatus& s) {
    deposition.update(s.step, s.t, spec.dt, {{"rms speed", s.v_rms}, {"ke per grain", s.ke_per_grain}});
  }, &rep);
  // The deposition's record lives beside the cached pile, so that every run (and every variant
  // of a sweep, whichever of them deposited it) gets the same deposition.csv.
  const std::filesystem::path record = dir / ("deposition_" + pile_key(spec));
  const auto copy_record = [&] {
    if (!root || !std::filesystem::exists(record)) return;
    std::filesystem::create_directories(ctx.out_dir);
    std::filesystem::copy_file(record, ctx.out_dir / "deposition.csv",
                               std::filesystem::copy_options::overwrite_existing);
  };
  if (!generated || rep.history.empty()) {
    copy_record();
    return pile;
  }
  const DepositStatus& last = rep.last();
  deposition.finish(last.step, last.t);
  if (!root) return pile;
  char criterion[96];
  if (spec.rest == "energy") std::snprintf(criterion, sizeof criterion, "at rest below %.3g J", last.ke_rest);
  else std::snprintf(criterion, sizeof criterion, "at rest below %g m/s RMS", spec.rest_speed);
  std::printf("jig: pile deposited in %.1f s wall: %zu grains, %ld steps (%.3f s), kinetic energy per grain %.3g J "
              "(%s), RMS speed %.3g m/s, height %.4f m, %s\n",
              rep.wall_s, pile.size(), last.step, last.t, last.ke_per_grain, criterion, last.v_rms, pile.height(),
              last.at_rest ? "at rest" : "NOT at rest");
  if (!last.at_rest && spec.rest == "energy")
    std::fprintf(stderr, "jig: warning: the deposition stopped at jig.pile_max_time = %g s without coming to rest "
                 "(kinetic energy per grain %.3g J, threshold %.3g J held %g s)\n", spec.max_time,
                 last.ke_per_grain, last.ke_rest, spec.rest_time);
  else if (!last.at_rest)
    std::fprintf(stderr, "jig: warning: the deposition stopped at jig.pile_max_time = %g s without coming to rest "
                 "(RMS speed %.3g m/s, jig.pile_rest_speed %g m/s)\n", spec.max_time, last.v_rms, spec.rest_speed);
  std::filesystem::path tmp = record;
  tmp += ".tmp";
  write_deposition_csv(tmp, rep);
  std::filesystem::rename(tmp, record);
  copy_record();
  return pile;
}

/// Water at rest with the hydrostatic pressure p = ρ g (H − y), H the top of the mesh.
void hydrostatic_start(const Mesh& mesh, const fluid::FluidProblem& problem, fluid::FluidSolver& fluid) {
  std::vector<Vec3> u(mesh.n_nodes(), Vec3::Zero());
  std::vector<double> p(mesh.n_nodes());
  const double top = mesh.upper().y();
  for (std::size_t i = 0; i < p.size(); ++i)
    p[i] = -problem.properties.density * problem.properties.gravity.y() * (top - mesh.node(i).y());
  fluid.set_state(u, p);
}

nscd::NscdSettings nscd_settings(const Case& c) { return nscd::read_nscd_keys(c, "grains.", false); }


/// Everything of one jig run, set up from the case; run() is the time loop.
class JigRun {
 public:
  JigRun(const Case& c, const RunContext& ctx)
      : c_(c), ctx_(ctx), root_(mpi_rank() == 0), mesh_(cases::timed_case_mesh(c, ctx.smoke, timers_)), problem_(jig_fluid_problem(c, mesh_.dim())),
        spec_(pile_spec(c)) {
    fluid::check_fluid_boundaries(c, mesh_);
    if (ctx.smoke) thin_smoke_bed(spec_);
    {
      auto _ = timers_.scope("initial pile");
      pile_ = initial_pile(c, ctx, spec_, root_);
    }
    fluid_ = std::make_unique<fluid::FluidSolver>(mesh_, problem_);
    hydrostatic_start(mesh_, problem_, *fluid_);
    grains_ = std::make_unique<nscd::GrainSystem>(3, nscd_settings(c));
    build_grains(c, mesh_, spec_, pile_, *grains_);
    if (root_ && ctx.restart.empty()) cases::warn_start_placement(*grains_);
    coupled_ = std::make_unique<coupling::CoupledSolver>(mesh_, *fluid_, *grains_, coupling::coupling_settings(c, problem_.properties.gravity, false),
                                                         std::vector<coupling::GrainShape>{}, &timers_);
    coupled_->initialize();
    // ---- restart (docs/RESTART.md): the checkpoint's state over the run built again
    ck_ = cases::restart_checkpoint(ctx);
    if (ck_) {
      grains_->restore_state(*ck_, "grains/");
      fluid_->restore_state(*ck_, "fluid/");
      coupled_->restore_state(*ck_, "coupling/");
    }
  }

  int run() {
    const double dt = c_.real("time.dt"), period = c_.real("jig.period");
    double cycles = c_.real("jig.cycles"), t_end = cycles * period;
    if (ctx_.smoke) {
      t_end = std::min(t_end, 20 * dt);
      cycles = t_end / period;
    }
    const long n_steps = static_cast<long>(std::llround(t_end / dt));
    const long steps_per_cycle = static_cast<long>(std::llround(period / dt));
    const long sample_every = c_.integer("jig.sample_every");
    announce(dt, cycles);
    JigOutputs out(c_, ctx_, mesh_, root_, ck_.get());
    OutputClock clock = cases::output_clock(c_, ck_.get());
    CheckpointSchedule checkpoints(c_, ctx_.out_dir);
    Progress progress(t_end, cases::log_every(c_, ctx_), ctx_.quiet || !root_);
    if (ck_) {
      out.rescale_speed_map(*ck_, t_end);
    } else {
      clock.due(0.0);
      write_fields(out, 0.0);
      auto s = snapshot(*grains_, spec_.rho_light, spec_.rho_heavy);
      out.layers(0, 0.0, s, spec_.rho_light, spec_.rho_heavy);
      out.sample(0.0, 0.0, s, coupling::CoupledReport{});
    }
    long warnings = ck_ ? ck_->get<long>("run/warnings") : 0;
    for (long step = cases::first_step(ck_.get()); step <= n_steps; ++step) {
      const coupling::CoupledReport r = coupled_->step(dt);
      const double t = step * dt;
      warnings += report_warnings(r, step, t);
      out.probes(*fluid_, t);
      {
        auto _ = timers_.scope("metrics");
        const bool sample = step % sample_every == 0, cycle_end = step % steps_per_cycle == 0;
        if (sample || cycle_end) {
          auto s = snapshot(*grains_, spec_.rho_light, spec_.rho_heavy);
          if (sample) {
            out.sample(t, sample_every * dt, s, r);
            out.speed(s, sample_every * dt / t_end);
          }
          if (cycle_end) out.layers(static_cast<int>(step / steps_per_cycle), t, s, spec_.rho_light, spec_.rho_heavy);
        }
      }
      if (clock.due(t)) write_fields(out, t);
      progress.update(step, t, dt,
                      {{"grains", double(r.grains.n_grains)}, {"contacts", double(r.grains.n_contacts)},
                       {"sub", double(r.grains.n_substeps)}, {"newton", double(r.fluid.newton_iterations)},
                       {"rho_sup", out.rho_sup()}});
      if (checkpoints.due(step, step == n_steps)) {
        auto _ = timers_.scope("checkpoint");
        CheckpointWriter w = cases::begin_checkpoint(c_, ctx_, step, clock);
        save_state(w, out, warnings, t_end);
        checkpoints.write(w, step);
      }
    }
    progress.finish(n_steps, n_steps * dt);
    // the whole run, meshing and the pile (deposited or read) included
    const double wall = wall_seconds();
    out.finish(c_, wall, cycles, pile_.size());
    if (root_) {
      std::printf("%s", timers_.table(wall).c_str());
      // r = <rho_int/rho_ext>: below 1 the centre is lighter (docs/CASES.md §1.3)
      std::printf("jig: %zu grains, %.3g cycles, r = %.4f (< 1: light grains in the central column, > 1: along the "
                  "walls), final rho_sup = %.1f kg/m^3, %ld contact warnings\n",
                  pile_.size(), cycles, out.ratio_mean(), out.rho_sup(), warnings);
    }
    return 0;
  }

 private:
  void announce(double dt, double cycles) const {
    if (!root_) return;
    std::printf("jig: %zu grains (%s below %s: %s), fluid %zu nodes / %zu tets / %ld dofs (%s), dt %.2e s, %.3g cycles, %d grain thread(s)\n",
                pile_.size(), c_.string("jig.light").c_str(), c_.string("jig.heavy").c_str(),
                spec_.configuration.c_str(), mesh_.n_nodes(), mesh_.n_cells(), fluid_->n_dofs(),
                fluid_->solver_description().c_str(), dt, cycles, omp_get_max_threads());
    for (const auto& shape : grains_->shapes()) std::printf("  %s\n", nscd::describe(shape).c_str());
  }
  /// The whole run's wall time (s), the parts before a restart included.
  double wall_seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count() +
           (ck_ ? ck_->get<double>("run/wall") : 0.0);
  }
  /// A checkpoint's grains, fluid, coupling, outputs and the loop's own sums.
  void save_state(CheckpointWriter& w, const JigOutputs& out, long warnings, double t_end) {
    grains_->save_state(w, "grains/");
    fluid_->save_state(w, "fluid/");
    coupled_->save_state(w, "coupling/");
    out.save_state(w, t_end);
    w.put("run/warnings", warnings);
    w.put("run/wall", wall_seconds());
  }
  void write_fields(JigOutputs& out, double t) {
    auto _ = timers_.scope("output");
    out.fields(*fluid_, coupled_->porosity(), *grains_, t);
  }
  /// A contact solve out of budget is reported with the step, time and size; returns the count.
  long report_warnings(const coupling::CoupledReport& r, long step, double t) const {
    return root_ ? cases::report_contact_warnings(r.grains, step, t) : r.grains.n_warnings;
  }

  const Case& c_;
  const RunContext& ctx_;
  bool root_;
  PhaseTimers timers_;
  /// The run's start (before meshing and the pile): the timing table's 100 %.
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  Mesh mesh_;
  fluid::FluidProblem problem_;
  PileSpec spec_;
  Pile pile_;
  std::unique_ptr<fluid::FluidSolver> fluid_;
  std::unique_ptr<nscd::GrainSystem> grains_;
  std::unique_ptr<coupling::CoupledSolver> coupled_;
  std::unique_ptr<CheckpointReader> ck_;  ///< a restart's checkpoint, else null
};

int run_jig(const Case& c, const RunContext& ctx) {
  fluid::ensure_petsc_initialized();
  JigRun run(c, ctx);
  return run.run();
}

}  // namespace

void register_jig_case() {
  CaseRunner r{.doc = "water jig: a binary bed in pulsed water stratifying by density (docs/CASES.md)",
               .declare = declare_jig,
               .check = check_jig,
               .run = run_jig,
               .post_script = "plot_jig.py",
               .post_options = {{"--measured", "jig: CSV of a measured profile (height, x_L): Pearson correlation", true},
                                {"--cycles", "jig: cycles to draw in the composition plot, e.g. 0,5,10,21", false}},
               .restart_free_keys = {"jig.cycles"}};
  add_case_runner("jig", std::move(r));
}

}  // namespace sortflow::jig
