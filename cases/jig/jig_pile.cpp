#include "cases/jig/jig_pile.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_scene.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/nscd_keys.h"

namespace sortflow::jig {

double Pile::height() const {
  double h = 0;
  for (std::size_t i = 0; i < x.size(); ++i) h = std::max(h, x[i].y() + radius[i]);
  return h;
}

bool Pile::has_clusters() const {
  return std::any_of(shape.begin(), shape.end(), [](int k) { return k >= 0; });
}

void draw_grains(const PileSpec& spec, std::vector<double>& radius, std::vector<int>& species,
                 std::vector<int>& shape) {
  std::mt19937_64 rng(spec.seed * 7919 + 17);
  std::uniform_real_distribution<double> d(spec.d_min, spec.d_max), u(0.0, 1.0);
  radius.clear();
  species.clear();
  shape.clear();
  for (int s = 0; s < 2; ++s) {
    const double rho = s == 0 ? spec.rho_light : spec.rho_heavy;
    const double target = s == 0 ? spec.mass_light : spec.mass_heavy;
    const nscd::MaterialShapes& ms = spec.species_shapes(s);
    double m = 0;
    while (true) {
      double r, mi;
      int k = -1;
      if (ms.empty()) {
        r = 0.5 * d(rng);
        mi = rho * 4.0 / 3.0 * M_PI * r * r * r;
      } else {
        k = ms.pick(u(rng));
        r = spec.shapes.at(k).bounding_radius;
        mi = rho * spec.shapes[k].volume;
      }
      // stop at the count whose mass is closest to the target
      if (m + mi > target && (m + mi - target) > (target - m)) break;
      radius.push_back(r);
      species.push_back(s);
      shape.push_back(k);
      m += mi;
    }
  }
}

namespace {

/// Order of the lattice sites from the bottom: inverse = light first, mixed = shuffled.
std::vector<std::size_t> site_order(const PileSpec& spec, std::size_t n) {
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  if (spec.configuration == "mixed") {
    std::mt19937_64 rng(spec.seed * 104729 + 3);
    std::shuffle(order.begin(), order.end(), rng);
  } else if (spec.configuration != "inverse") {
    throw std::invalid_argument("pile configuration must be inverse or mixed, got " + spec.configuration);
  }
  return order;
}

/// The loose lattice the grains start from: spacing 1.06 the largest diameter (a cluster's:
/// its bounding sphere's), at least n sites.
nscd::FilledGrains lattice_sites(const PileSpec& spec, const std::vector<double>& radius, const std::vector<int>& shape) {
  const std::size_t n = radius.size();
  double d_site = spec.d_max;
  for (std::size_t i = 0; i < n; ++i)
    if (shape[i] >= 0) d_site = std::max(d_site, 2 * radius[i]);
  nscd::FillSpec fill;
  fill.dim = 3;
  fill.lo = Vec3(0, 0, 0);
  fill.hi = Vec3(spec.width_x, 1e3, spec.width_z);
  fill.r_min = fill.r_max = 0.5 * d_site;
  fill.spacing = 1.06 * d_site;
  fill.jitter = 0.02 * d_site;
  fill.n_max = static_cast<long>(n);
  fill.seed = spec.seed;
  nscd::FilledGrains sites = nscd::lattice_fill(fill);
  if (sites.x.size() < n) throw std::runtime_error("pile: the lattice holds fewer grains than the mixture");
  return sites;
}

/// The deposition's contact problem: dry, inelastic, one friction for grains and walls, in
/// the open-topped tank; the spec's shapes registered.
void setup_deposition(const PileSpec& spec, nscd::GrainSystem& sys) {
  const int m_light = sys.laws().add_material({"light", spec.rho_light});
  const int m_heavy = sys.laws().add_material({"heavy", spec.rho_heavy});
  const int m_wall = sys.laws().add_material({"wall", 1.0});
  sys.laws().set_default(nscd::PairLaw{0.0, spec.friction, 0.0});
  (void)m_light;
  (void)m_heavy;
  const int g = sys.obstacles().add_group("tank", m_wall);
  sys.obstacles().add_box_container(Vec3(0, 0, 0), Vec3(spec.width_x, 1e3, spec.width_z), {"-x", "+x", "-y", "-z", "+z"}, g);
  for (const auto& s : spec.shapes) sys.add_shape(s);
}

/// E_k = Σ (½ m |v|² + ½ ω·I ω) (J); a cluster's ω in its body frame against its principal
/// moments.
double kinetic_energy(const nscd::Grains& gr) {
  double e = 0;
  for (Index i = 0; i < gr.size(); ++i) {
    e += 0.5 * gr.mass[i] * gr.v[i].squaredNorm();
    if (gr.shape[i] < 0) {
      if (gr.inv_inertia[i] > 0) e += 0.5 * gr.w[i].squaredNorm() / gr.inv_inertia[i];
    } else {
      const Vec3 wb = gr.q[i].conjugate() * gr.w[i];
      for (int k = 0; k < 3; ++k)
        if (gr.inv_inertia_body[i][k] > 0) e += 0.5 * wb[k] * wb[k] / gr.inv_inertia_body[i][k];
    }
  }
  return e;
}

/// rest = "rms_speed" (earlier versions, unchanged): steps under gravity until the RMS speed
/// is below spec.rest_speed after 0.2 s, or spec.max_time.
/// rest = "energy": until E_k per grain has stayed below E_rest for spec.rest_time, or
/// spec.max_time (jig_pile.h).
void settle(const PileSpec& spec, nscd::GrainSystem& sys, const DepositProgress& progress, DepositReport& report) {
  const Vec3 gravity(0, -9.81, 0);
  const bool energy = spec.rest == "energy";
  DepositStatus st;
  st.ke_rest = energy ? rest_energy_threshold(spec) : 0.0;
  // the coarse tolerance of the collapse: E_rest scales with tol, so its switch energy is
  // E_rest settle_tol / (tol rest_energy) = m̄ g settle_tol
  bool coarse = energy && spec.settle_tol > spec.tol;
  const double ke_switch = coarse ? st.ke_rest * spec.settle_tol / (spec.tol * spec.rest_energy) : 0.0;
  if (coarse) sys.settings().tol = spec.settle_tol;
  bool collapsing = false;  // the lattice starts at rest: switch once E_k has risen above and fallen below
  double t = 0, vrms = 1e9;
  while (t < spec.max_time) {
    auto& gr = sys.grains();
    for (Index i = 0; i < gr.size(); ++i) {
      gr.force[i] = gr.mass[i] * gravity;
      gr.torque[i] = Vec3::Zero();
    }
    sys.step(spec.dt);
    t += spec.dt;
    // At rest on the RMS speed: a few rattlers (grains caged loosely in the packing, top
    // grains rolling into a hollow) keep the largest speed at 1-5 cm/s for seconds in a pile
    // of 20,000 while the bulk has long stopped.
    double v2 = 0;
    for (Index i = 0; i < gr.size(); ++i) v2 += gr.v[i].squaredNorm();
    const double n = static_cast<double>(std::max<Index>(1, gr.size()));
    vrms = std::sqrt(v2 / n);
    ++st.step;
    st.t = t;
    st.v_rms = vrms;
    st.ke_per_grain = kinetic_energy(gr) / n;
    st.substeps = sys.diagnostics().n_substeps;
    st.pops = sys.diagnostics().pops;
    st.tol = sys.settings().tol;
    if (coarse && st.ke_per_grain >= ke_switch) collapsing = true;
    if (coarse && collapsing && st.ke_per_grain < ke_switch) {
      coarse = false;
      sys.settings().tol = spec.tol;
    }
    if (coarse) {
      st.at_rest = false;
    } else if (energy) {
      if (st.ke_per_grain >= st.ke_rest) st.below_since = -1;
      else if (st.below_since < 0) st.below_since = t - spec.dt;  // below from the step's start
      st.at_rest = st.below_since >= 0 && t - st.below_since >= spec.rest_time - 1e-9;
    } else {
      st.at_rest = t > 0.2 && vrms < spec.rest_speed;
    }
    report.history.push_back(st);
    if (progress) progress(st);
    if (st.at_rest) break;
  }
}

}  // namespace

double rest_energy_threshold(const PileSpec& spec) {
  std::vector<double> radius;
  std::vector<int> species, shape;
  draw_grains(spec, radius, species, shape);
  double m = 0;
  for (std::size_t i = 0; i < radius.size(); ++i) {
    const double rho = species[i] ? spec.rho_heavy : spec.rho_light;
    m += shape[i] < 0 ? rho * 4.0 / 3.0 * M_PI * radius[i] * radius[i] * radius[i] : rho * spec.shapes.at(shape[i]).volume;
  }
  return spec.rest_energy * m / std::max<std::size_t>(1, radius.size()) * 9.81 * spec.tol;
}

Pile deposit_pile(const PileSpec& spec, const DepositProgress& progress, DepositReport* report) {
  if (spec.rest != "energy" && spec.rest != "rms_speed")
    throw std::invalid_argument("pile rest criterion must be energy or rms_speed, got " + spec.rest);
  if (spec.overlap_correction != "velocity" && spec.overlap_correction != "position")
    throw std::invalid_argument("pile overlap correction must be velocity or position, got " + spec.overlap_correction);
  const auto started = std::chrono::steady_clock::now();
  std::vector<double> radius;
  std::vector<int> species, shape;
  draw_grains(spec, radius, species, shape);
  const std::size_t n = radius.size();
  const std::vector<std::size_t> order = site_order(spec, n);
  const nscd::FilledGrains sites = lattice_sites(spec, radius, shape);
  nscd::NscdSettings settings;
  settings.tol = spec.tol;
  settings.slop = spec.slop;  // 0.5 and 0.2: the pile comes to rest (NscdSettings)
  settings.requeue = spec.requeue;
  settings.overlap_correction = spec.overlap_correction;
  if (spec.regions) {  // two regions whatever the threads: the same pile on any machine
    settings.min_rows_parallel = nscd::kParallelSolveRows;
    settings.n_regions = 2;
  }
  if (n < 4000) settings.n_threads = 1;  // small piles: OpenMP regions cost more than they save
  nscd::GrainSystem sys(3, settings);
  setup_deposition(spec, sys);
  // clusters at uniformly random orientations, drawn in the order of the sites (seeded)
  std::mt19937_64 turn(spec.seed * 15485863 + 29);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    const double rho = species[i] ? spec.rho_heavy : spec.rho_light;
    if (shape[i] < 0) {
      sys.grains().add(sites.x[k], radius[i], rho, species[i]);
    } else {
      const double u1 = u(turn), u2 = u(turn), u3 = u(turn);
      sys.add_cluster(sites.x[k], nscd::uniform_rotation(u1, u2, u3), shape[i], rho, species[i]);
    }
  }
  DepositReport local;
  DepositReport& rep = report ? *report : local;
  rep.history.clear();
  settle(spec, sys, progress, rep);
  rep.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  Pile pile;
  const auto& gr = sys.grains();
  for (Index i = 0; i < gr.size(); ++i) {
    pile.x.push_back(gr.x[i]);
    pile.radius.push_back(gr.radius[i]);
    pile.species.push_back(gr.material[i]);
    pile.shape.push_back(gr.shape[i]);
    pile.q.push_back(gr.shape[i] >= 0 ? gr.q[i] : Eigen::Quaterniond::Identity());
  }
  return pile;
}

std::string pile_key(const PileSpec& s) {
  std::ostringstream os;
  os.precision(10);
  os << s.width_x << "," << s.width_z << "," << s.d_min << "," << s.d_max << "," << s.rho_light << "," << s.rho_heavy
     << "," << s.mass_light << "," << s.mass_heavy << "," << s.configuration << "," << s.seed << "," << s.friction
     << "," << s.dt << "," << s.max_time;
  // rms_speed: the text of earlier versions, so that their cached piles are found again
  if (s.rest == "rms_speed") os << "," << s.rest_speed << ",rms," << s.tol;
  else os << ",energy," << s.rest_energy << "," << s.rest_time << "," << s.tol;
  if (s.rest == "energy" && s.settle_tol > s.tol) os << ",settle_tol," << s.settle_tol;
  if (s.slop != 0.0 || s.requeue != 1.0) os << ",slop," << s.slop << "," << s.requeue;
  if (s.overlap_correction != "velocity") os << ",overlap," << s.overlap_correction;
  if (s.regions) os << ",regions,2";
  for (int sp = 0; sp < 2 && s.has_clusters(); ++sp) {  // each species' shapes, member by member
    const nscd::MaterialShapes& ms = s.species_shapes(sp);
    os << (sp == 0 ? ",shapes_light" : ",shapes_heavy");
    for (std::size_t k = 0; k < ms.shape.size(); ++k) {
      const nscd::ClusterShape& shape = s.shapes.at(ms.shape[k]);
      os << "," << shape.name << "," << ms.cumulative[k];
      for (Index j = 0; j < shape.size(); ++j)
        os << "," << shape.offsets[j].x() << "," << shape.offsets[j].y() << "," << shape.offsets[j].z() << ","
           << shape.radii[j];
    }
  }
  // FNV-1a of the spec text: a stable short name.
  std::uint64_t h = 1469598103934665603ull;
  for (char c : os.str()) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "pile_%s_s%llu_%016llx.csv", s.configuration.c_str(),
                static_cast<unsigned long long>(s.seed), static_cast<unsigned long long>(h));
  return buf;
}

namespace {

const char* kSphereHeader = "x,y,z,radius,species";
const char* kClusterHeader = "x,y,z,radius,species,shape,qw,qx,qy,qz";

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream ls(line);
  while (std::getline(ls, field, ',')) out.push_back(field);
  return out;
}

}  // namespace

void save_pile(const std::filesystem::path& path, const Pile& pile, const std::vector<std::string>& shape_names) {
  std::filesystem::create_directories(path.parent_path());
  auto tmp = path;
  tmp += ".tmp" + std::to_string(getpid());
  const bool clusters = pile.has_clusters();
  {
    std::ofstream out(tmp);
    out.precision(17);
    out << (clusters ? kClusterHeader : kSphereHeader) << "\n";
    for (std::size_t i = 0; i < pile.size(); ++i) {
      out << pile.x[i].x() << "," << pile.x[i].y() << "," << pile.x[i].z() << "," << pile.radius[i] << ","
          << pile.species[i];
      if (clusters) {
        const int k = pile.shape[i];
        if (k >= static_cast<int>(shape_names.size())) throw std::runtime_error("save_pile: a shape without a name");
        const Eigen::Quaterniond& q = pile.q[i];
        out << "," << (k < 0 ? std::string("-") : shape_names[k]) << "," << q.w() << "," << q.x() << "," << q.y()
            << "," << q.z();
      }
      out << "\n";
    }
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

Pile load_pile(const std::filesystem::path& path, const std::vector<std::string>& shape_names) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read pile " + path.string());
  Pile p;
  std::string line;
  std::getline(in, line);
  const bool clusters = line.rfind(kClusterHeader, 0) == 0;
  long row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (clusters) {
      const auto f = split_commas(line);
      if (f.size() != 10) continue;
      int k = -1;
      if (f[5] != "-") {
        k = static_cast<int>(std::find(shape_names.begin(), shape_names.end(), f[5]) - shape_names.begin());
        if (k == static_cast<int>(shape_names.size()))
          throw std::runtime_error("pile " + path.string() + ":" + std::to_string(row) + ": shape '" + f[5] +
                                   "' is not a shape of the case");
      }
      p.x.emplace_back(std::stod(f[0]), std::stod(f[1]), std::stod(f[2]));
      p.radius.push_back(std::stod(f[3]));
      p.species.push_back(std::stoi(f[4]));
      p.shape.push_back(k);
      // 17 digits give the saved orientation back exactly; a file written by hand may need
      // normalising
      Eigen::Quaterniond q(std::stod(f[6]), std::stod(f[7]), std::stod(f[8]), std::stod(f[9]));
      if (std::abs(q.norm() - 1) > 1e-12) q.normalize();
      p.q.push_back(q);
      continue;
    }
    std::istringstream ls(line);
    double v[5];
    char comma;
    ls >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3] >> comma >> v[4];
    if (!ls) continue;
    p.x.emplace_back(v[0], v[1], v[2]);
    p.radius.push_back(v[3]);
    p.species.push_back(static_cast<int>(v[4]));
    p.shape.push_back(-1);
    p.q.push_back(Eigen::Quaterniond::Identity());
  }
  return p;
}

Pile cached_pile(const std::filesystem::path& dir, const PileSpec& spec, bool* generated,
                 const DepositProgress& progress, DepositReport* report) {
  const auto path = dir / pile_key(spec);
  std::vector<std::string> names;
  for (const auto& s : spec.shapes) names.push_back(s.name);
  if (std::filesystem::exists(path)) {
    if (generated) *generated = false;
    return load_pile(path, names);
  }
  Pile p = deposit_pile(spec, progress, report);
  save_pile(path, p, names);
  if (generated) *generated = true;
  return p;
}

}  // namespace sortflow::jig
