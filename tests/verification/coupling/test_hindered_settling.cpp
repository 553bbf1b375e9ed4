// Hindered settling of a uniform suspension (2D, two-way coupled, dallavalle β = 1.8).
//
// Set-up: a closed 8 × 16 cm box of water (slip side walls, so the interior flow is 1D;
// no-slip top and bottom), filled with 1 mm glass disks (2500 kg/m³) on a square lattice of
// spacing s aligned with the 8 mm fluid cells (h/s = 2, 3, 4, 5), solid (area) fractions
// ε = π r²/s² = 0.049, 0.110, 0.196, 0.307; released from rest; the mean vertical velocity of
// the disks in the middle of the box (0.3 H < y < 0.7 H, away from the clear layer growing at
// the top and the sediment growing at the bottom) is measured at t = 0.15 s (≥ 6 relaxation
// times).
//
// Hand prediction (uniform suspension, steady, porosity φ = 1 − ε, grain velocity v_p, fluid
// intrinsic velocity u_f, vertical components, g = 9.81 m/s² downwards):
//   closed box, no net volume flux through a horizontal section:  φ u_f + (1 − φ) v_p = 0
//     ⇒ intrinsic slip w = u_f − v_p = −v_p/φ;
//   fluid momentum (VANS, −φ∇p form):   0 = −φ dp/dy − φ ρ g − n F       (n grains per volume,
//                                                                         F drag on a grain, up)
//   grain:                              0 = −ρ_p V g − V dp/dy + F
//   ⇒ dp/dy = −ρ g − n F/φ, and with nV = 1 − φ:  F = φ (ρ_p − ρ) V g
//   (the mixture is hydrostatic, dp/dy = −(φρ + (1−φ)ρ_p) g). With F = γ(w, φ) w this gives
//        γ(w, φ) w = φ (ρ_p − ρ) V g,      v_p = −φ w,
//   solved for w by Newton's method. In 2D the coupling scales the sphere γ by πr²/(4/3 πr³)
//   so the disk obeys the same balance with the sphere's V.
// Checks: |v_p| decreases strictly with ε, the hand |v_p| too, and each measured value is
// within 1 % of the hand value at the nominal φ = 1 − ε (printed with the mean φ sampled at
// the measured grains).
#include "coupling_test_util.h"

#include <cmath>
#include <cstdio>

#include "coupling/coupled_solver.h"

using coupling_test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)

using namespace sortflow;

namespace {

const double kRho = 1000.0, kRhoP = 2500.0, kD = 1e-3, kG = 9.81;

/// |v_p| of the hand balance γ(w, φ) w = φ (ρ_p − ρ) V g, v_p = φ w.
double hand_speed(const coupling::DragLaw& law, double phi) {
  const double V = M_PI * kD * kD * kD / 6, W = phi * (kRhoP - kRho) * V * kG;
  coupling::DragInput in{kRho, 1e-3, phi, kD, 0.1, 1, 1};
  auto f = [&](double w) {
    in.slip = w;
    return law.gamma(in) * w - W;
  };
  double w = 0.05;
  for (int it = 0; it < 100; ++it) {
    const double fw = f(w), df = (f(w * (1 + 1e-7)) - fw) / (w * 1e-7);
    const double nw = std::max(w - fw / df, 0.1 * w);
    if (std::abs(nw - w) < 1e-14 * w) break;
    w = nw;
  }
  return phi * w;
}

fluid::FluidProblem slip_box() {
  fluid::FluidProblem p = coupling_test::water_box(2);
  for (auto& b : p.boundaries)
    if (b.group == "left" || b.group == "right") b.kind = fluid::BoundaryKind::slip;
  return p;
}

struct Result {
  double eps, v, phi_grains;
  int n_grains, n_measured;
};

Result settle(int per_h) {
  const double Lx = 0.08, Ly = 0.16, h = 0.008;
  Mesh mesh = make_box_mesh(2, {10, 20, 0}, Vec3(Lx, Ly, 0));
  fluid::FluidSolver fluid(mesh, slip_box());
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(2, ns);
  const int glass = grains.laws().add_material({"glass", kRhoP});
  const int wall = grains.laws().add_material({"wall", 1.0});
  grains.laws().set(glass, glass, nscd::PairLaw{0.0, 0.3, 0.0});
  grains.laws().set(glass, wall, nscd::PairLaw{0.0, 0.3, 0.0});
  const int box = grains.obstacles().add_group("box", wall);
  grains.obstacles().add_box_container(Vec3::Zero(), Vec3(Lx, Ly, 0), {"-x", "+x", "-y", "+y"}, box);
  const double s = h / per_h;
  const int nx = static_cast<int>(std::lround(Lx / s)), ny = static_cast<int>(std::lround(Ly / s));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) grains.grains().add(Vec3((i + 0.5) * s, (j + 0.5) * s, 0), kD / 2, kRhoP, glass);
  coupling::CouplingSettings cs;
  coupling::CoupledSolver coupled(mesh, fluid, grains, cs);
  coupled.initialize();
  const double dt = 2e-3;
  for (int k = 0; k < 75; ++k) coupled.step(dt);
  PointLocator loc(mesh);
  const auto& g = grains.grains();
  double v = 0, phi = 0;
  int n = 0;
  for (Index p = 0; p < g.size(); ++p) {
    if (g.x[p].y() < 0.3 * Ly || g.x[p].y() > 0.7 * Ly) continue;
    v += -g.v[p].y();
    auto w = loc.locate(g.x[p]);
    phi += fluid.sample(w.cell, w.bary).phi;
    ++n;
  }
  return {M_PI * kD * kD / 4 / (s * s), v / n, phi / n, static_cast<int>(g.size()), n};
}

}  // namespace

TEST_CASE("hindered settling follows the drag law's porosity function", "[coupling][hindered]") {
  auto law = coupling::drag_laws().get("dallavalle")({1.0, 1.8});
  std::vector<Result> res;
  std::vector<double> hand;
  for (int per_h : {2, 3, 4, 5}) {
    res.push_back(settle(per_h));
    const Result& r = res.back();
    hand.push_back(hand_speed(*law, 1 - r.eps));
    std::printf("eps %.4f (%5d disks, %4d measured): |v_p| %.5f m/s, hand %.5f m/s (%+.2f %%); mean phi at the "
                "grains %.4f (nominal %.4f), hand at it %.5f m/s; |v_p|/v_single %.4f\n",
                r.eps, r.n_grains, r.n_measured, r.v, hand.back(), 100 * (r.v / hand.back() - 1), r.phi_grains,
                1 - r.eps, hand_speed(*law, r.phi_grains), r.v / hand_speed(*law, 1.0));
  }
  for (std::size_t k = 1; k < res.size(); ++k) {
    CHECK(res[k].v < res[k - 1].v);
    CHECK(hand[k] < hand[k - 1]);
  }
  for (std::size_t k = 0; k < res.size(); ++k) CHECK(res[k].v == Approx(hand[k]).epsilon(0.01));
}
