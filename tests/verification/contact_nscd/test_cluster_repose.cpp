// Angle of repose of rigid clusters against spheres (issue 17): a pile of 3-sphere chains has a
// larger angle of repose than the same pile of spheres of equal volume, and both come to rest.
//
// Protocol (the same for both piles, seeded): N grains are placed by random sequential
// addition (random centres and, for the chains, uniformly random orientations; a grain is kept
// when none of its member spheres overlaps another's or a wall) in a column [0, L0] × [0, H_f] ×
// [0, W] (y up) to a solid fraction of 0.25, between a back wall x = 0, side walls z = 0 and
// z = W, a floor y = 0 and a gate x = L0. They settle under gravity for t_open = 0.4 s; the
// gate is then pulled away in +x at 10 m/s (faster than any grain: it never touches them
// again) and the column collapses into a heap along the channel (a dam break between walls).
// Run until at rest (below), at most t_max = 3 s.
//   Chains: cylinder_members(L = 10 mm, D = 4 mm, 3 spheres; neighbours 3 mm apart), d_eq their
//   volume-equivalent diameter (5.66 mm); spheres of diameter d_eq, the same density 2500 kg/m³.
//   Channel W = L0 = 5 d_eq; N = 200 gives a settled column ~2 L0 high. Laws: grain–grain
//   μ = 0.5, e = 0, no rolling resistance; grain–walls μ = 0.5 and rolling resistance μ_r = 0.1
//   so that grains rolling out on the floor stop (without it a sphere rolls on forever).
//   NSCD tol 5e-6 m (1e-3 d_eq), slop 0.5, requeue 0.2 (the grains runner's rest settings),
//   dt = 2 ms.
// Angle (the method): the free surface's height in bins of width d_eq along x from the back
// wall, h_k = the highest point (y + r) of the member spheres whose centres lie in bin k;
// the angle α = atan(-s), s the least-squares slope of h_k against the bin centre x_k over the
// bins with 0.2 h_max <= h_k <= 0.8 h_max (the heap's flank, without its crest at the back wall
// nor the thin toe of grains rolled out), h_max = max h_k.
// Rest: the kinetic energy per grain below 1e-5 m g d_eq (an rms speed of ~1 mm/s, 0.2 d_eq per
// second, ten times below the jig deposition's rest speed of 5 mm/s for 1 cm beads) and below
// 1e-3 of its peak during the collapse; for the chains the whole kinetic energy (translation
// and rotation), for the spheres their translation. (First written as the whole kinetic energy
// for both: the sphere heap stopped moving, but spheres rolled out onto the floor kept
// spinning about the vertical, up to 55 rad/s at 3 s, their centres at rest: the contact laws
// have no torsional friction, so a sphere's spin about its only contact normal is never
// dissipated, a property of the laws and not of the heap. A chain spinning on the floor slides
// on its members' contacts, so its rotation is dissipated; the spheres' remaining rotational
// energy is printed.)
// Acceptance, stated before the runs: α_chains > α_spheres + 3°. Reasoning: frictional
// spheres without rolling resistance heap at ~20-24° (μ = 0.5), elongated clumps of aspect ratio
// 2-3 interlock and cannot roll about two of their axes, raising the angle by 5-10° in
// published DEM studies; a dam-break deposit's flank lies a few degrees below the static angle
// for both, and the fit over ~5-10 bins of a surface rough by ~d_eq on a run of ~10 d_eq is
// uncertain by ~2°: 3° is the margin that the interlocking must exceed.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/grain_scene.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/kinematic_driver.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81, rho = 2500.0;
constexpr double kOpen = 0.4, kMaxTime = 3.0, kDt = 2e-3;

struct Heap {
  double angle_deg = 0;
  double ke_per_grain = 0, ke_peak = 0,
         mgd = 0;       ///< J: the rest measure (chains: all, spheres: translation)
  double ke_total = 0;  ///< J per grain, translation and rotation
  double t_rest = 0;    ///< s; kMaxTime if not at rest
  int n_bins = 0;
  double h_max = 0, runout = 0;
};

/// The members of a candidate grain at x with orientation q (world frame).
void members_at(const ClusterShape* shape, double r_sphere, const Vec3& x,
                const Eigen::Quaterniond& q, std::vector<Vec3>& c, std::vector<double>& r) {
  c.clear();
  r.clear();
  if (!shape) {
    c.push_back(x);
    r.push_back(r_sphere);
    return;
  }
  for (Index k = 0; k < shape->size(); ++k) {
    c.push_back(x + q * shape->offsets[k]);
    r.push_back(shape->radii[k]);
  }
}

Heap collapse(bool chains, int n, std::uint64_t seed) {
  const ClusterShape chain = make_cluster_shape("chain", cylinder_members(10e-3, 4e-3, 3));
  const double d = chain.equivalent_diameter, L0 = 5 * d, W = 5 * d;
  const double v_grain = chain.volume;
  const double h_fill = n * v_grain / (0.25 * L0 * W);
  NscdSettings st;
  st.tol = 1e-3 * d;
  st.slop = 0.5;
  st.requeue = 0.2;
  st.n_threads = 1;
  GrainSystem sys(3, st);
  const int grain = sys.laws().add_material({"grain", rho});
  const int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set(grain, grain, PairLaw{0.0, 0.5, 0.0});
  sys.laws().set(grain, wall, PairLaw{0.0, 0.5, 0.1});
  auto& obs = sys.obstacles();
  const int walls = obs.add_group("walls", wall);
  obs.add_plane(Vec3::Zero(), Vec3::UnitY(), walls);
  obs.add_plane(Vec3::Zero(), Vec3::UnitX(), walls);
  obs.add_plane(Vec3::Zero(), Vec3::UnitZ(), walls);
  obs.add_plane(Vec3(0, 0, W), -Vec3::UnitZ(), walls);
  const int gate = obs.add_group(
      "gate", wall, std::make_unique<TranslationDriver>(Vec3(10, 0, 0), kOpen, kOpen + 0.1));
  obs.add_plane(Vec3(L0, 0, 0), -Vec3::UnitX(), gate);
  const int k_chain = chains ? sys.add_shape(chain) : -1;
  const ClusterShape* shape = chains ? &sys.shapes()[k_chain] : nullptr;

  // random sequential addition, members against members and walls
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> placed_c, cand_c;
  std::vector<double> placed_r, cand_r;
  long attempts = 0;
  while (sys.grains().size() < n) {
    REQUIRE(++attempts < 2000000);
    const Vec3 x(L0 * u(rng), h_fill * u(rng), W * u(rng));
    const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
    const Eigen::Quaterniond q = uniform_rotation(u1, u2, u3);
    members_at(shape, 0.5 * d, x, q, cand_c, cand_r);
    bool ok = true;
    for (std::size_t a = 0; a < cand_c.size() && ok; ++a) {
      const Vec3& c = cand_c[a];
      const double r = cand_r[a];
      if (c.x() < r || c.x() > L0 - r || c.y() < r || c.z() < r || c.z() > W - r) ok = false;
      for (std::size_t b = 0; b < placed_c.size() && ok; ++b)
        if ((placed_c[b] - c).squaredNorm() < (r + placed_r[b]) * (r + placed_r[b])) ok = false;
    }
    if (!ok) continue;
    placed_c.insert(placed_c.end(), cand_c.begin(), cand_c.end());
    placed_r.insert(placed_r.end(), cand_r.begin(), cand_r.end());
    if (chains)
      sys.add_cluster(x, q, k_chain, rho, grain);
    else
      sys.grains().add(x, 0.5 * d, rho, grain);
  }

  Heap h;
  h.mgd = rho * v_grain * g * d;
  h.t_rest = kMaxTime;
  double t = 0;
  while (t < kMaxTime - 1e-12) {
    Grains& gs = sys.grains();
    for (Index i = 0; i < gs.size(); ++i) {
      gs.force[i] = gs.mass[i] * Vec3(0, -g, 0);
      gs.torque[i].setZero();
    }
    sys.step(kDt);
    t += kDt;
    h.ke_total = gs.kinetic_energy() / n;
    double ke = h.ke_total;
    if (!chains) {
      ke = 0;
      for (Index i = 0; i < gs.size(); ++i) ke += 0.5 * gs.mass[i] * gs.v[i].squaredNorm() / n;
    }
    if (t > kOpen) h.ke_peak = std::max(h.ke_peak, ke);
    h.ke_per_grain = ke;
    if (t > kOpen + 0.2 && ke < 1e-5 * h.mgd && ke < 1e-3 * h.ke_peak) {
      h.t_rest = t;
      break;
    }
  }
  // the free surface in bins of d_eq along x
  std::vector<Vec3> xm;
  std::vector<double> rm;
  std::vector<Index> body;
  sys.member_spheres(xm, rm, body);
  double x_end = 0;
  for (const auto& c : xm) x_end = std::max(x_end, c.x());
  const int nb = static_cast<int>(x_end / d) + 1;
  std::vector<double> top(nb, 0.0);
  for (std::size_t k = 0; k < xm.size(); ++k) {
    const int b = std::clamp(static_cast<int>(xm[k].x() / d), 0, nb - 1);
    top[b] = std::max(top[b], xm[k].y() + rm[k]);
  }
  h.h_max = *std::max_element(top.begin(), top.end());
  h.runout = x_end;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int b = 0; b < nb; ++b) {
    if (top[b] < 0.2 * h.h_max || top[b] > 0.8 * h.h_max) continue;
    const double xc = (b + 0.5) * d;
    sx += xc;
    sy += top[b];
    sxx += xc * xc;
    sxy += xc * top[b];
    ++h.n_bins;
  }
  const double slope = (h.n_bins * sxy - sx * sy) / (h.n_bins * sxx - sx * sx);
  h.angle_deg = std::atan(-slope) * 180.0 / std::numbers::pi;
  return h;
}

void report(const char* what, const Heap& h) {
  std::printf(
      "repose %-8s angle %.1f deg (%d bins), h_max %.4f m, runout %.4f m, at rest at t = %.3f s, "
      "KE/grain %.2e J = %.2e m g d (peak %.2e J; with rotation %.2e J)\n",
      what, h.angle_deg, h.n_bins, h.h_max, h.runout, h.t_rest, h.ke_per_grain,
      h.ke_per_grain / h.mgd, h.ke_peak, h.ke_total);
}

}  // namespace

TEST_CASE("clusters: a heap of chains stands steeper than a heap of spheres, both at rest",
          "[cluster][repose]") {
  const int n = 200;
  const Heap spheres = collapse(false, n, 11);
  report("spheres", spheres);
  const Heap chains = collapse(true, n, 11);
  report("chains", chains);
  CHECK(spheres.n_bins >= 3);
  CHECK(chains.n_bins >= 3);
  CHECK(spheres.t_rest < kMaxTime);
  CHECK(chains.t_rest < kMaxTime);
  CHECK(spheres.ke_per_grain < 1e-5 * spheres.mgd);
  CHECK(chains.ke_per_grain < 1e-5 * chains.mgd);
  CHECK(chains.angle_deg > spheres.angle_deg + 3.0);
}
