// A fixed packed bed with a bottom inflow (2D, two-way coupled, CouplingSettings::fixed_grains).
//
// Set-up: a 4 × 16 cm column of water, inflow at the bottom with superficial velocity U
// (upwards), open top (p = 0), slip side walls (1D flow); a bed of 1.6 mm disks on a 2 mm
// square lattice (ε = π r²/s² = 0.503, φ_b = 0.497) between y = 4 cm and y = 10 cm, held in
// place; fluid cells 4 mm (bed and clear-fluid edges on mesh lines). Backward-Euler steps of
// 0.02 s to the steady state (1 s). The pressure drop is read at y₁ = 2 cm (below the bed) and
// y₂ = 12 cm (above), averaged across the column.
//
// Law prediction. Steady 1D flow, superficial velocity U uniform, bed porosity φ_b:
//   fluid momentum  0 = −φ dp/dy − φ ρ g − n F,   F = γ(U/φ_b, φ_b) U/φ_b the drag on one grain
//   (the law at the bed's intrinsic velocity U/φ_b; grains at rest), n = N/(W L) grains per
//   unit area, so dp/dy = −ρ g − n F/φ_b in the bed and, from y₁ to y₂ (clear fluid outside),
//        Δp − ρ g (y₂ − y₁) = N F / (W φ_b),
// the drag law integrated over the bed (W the column width; 2D: the sphere γ scaled by
// πr²/(4/3 πr³) as the coupling does). Checked within 2 % for U = 2 and 10 mm/s (the law's
// Reynolds-number dependence), and the grains did not move.
// Also printed: the same sum with the nodal φ sampled at each grain instead of φ_b. The P1
// projection of the lattice onto the criss-cross triangles aliases (interior nodal φ between
// ≈ 0.43 and 0.50 for φ_b = 0.497, nodes of valence 4 and 8), and since F/φ ∝ φ^(−β−2)
// roughly this grain-by-grain sum overestimates the law's bed value by ≈ 20 %; the measured
// pressure drop follows the bed value (≈ 1 % here), not that sum.
#include "coupling_test_util.h"

#include <cmath>
#include <cstdio>

#include "coupling/coupled_solver.h"
#include "core/expression.h"

using coupling_test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)

using namespace sortflow;

namespace {

const double kRho = 1000.0, kMu = 1e-3, kD = 1.6e-3, kG = 9.81;

double mean_pressure(const fluid::FluidSolver& f, const PointLocator& loc, double W, double y) {
  double p = 0;
  const int n = 41;
  for (int i = 0; i < n; ++i) {
    auto w = loc.locate(Vec3((i + 0.5) * W / n, y, 0));
    p += f.sample(w.cell, w.bary).p / n;
  }
  return p;
}

}  // namespace

TEST_CASE("pressure drop across a fixed packed bed matches the drag law integrated over the bed",
          "[coupling][packed_bed]") {
  auto law = coupling::drag_laws().get("dallavalle")({1.0, 1.8});
  const double W = 0.04, H = 0.16, s = 0.002, y_lo = 0.04, y_hi = 0.10, y1 = 0.02, y2 = 0.12;
  for (double U : {0.002, 0.01}) {
    Mesh mesh = make_box_mesh(2, {10, 40, 0}, Vec3(W, H, 0));
    fluid::FluidProblem pb = coupling_test::water_box(2);
    for (auto& b : pb.boundaries) {
      if (b.group == "left" || b.group == "right") b.kind = fluid::BoundaryKind::slip;
      if (b.group == "bottom") {
        b.kind = fluid::BoundaryKind::inflow;
        b.normal_velocity = Expression(U);
      }
      if (b.group == "top") {
        b.kind = fluid::BoundaryKind::pressure;
        b.pressure = Expression(0.0);
      }
    }
    pb.newton.one_step = false;
    fluid::FluidSolver fluid(mesh, pb);
    std::vector<Vec3> u0(mesh.n_nodes(), Vec3(0, U, 0));
    std::vector<double> p0(mesh.n_nodes());
    for (std::size_t i = 0; i < p0.size(); ++i) p0[i] = kRho * kG * (H - mesh.node(static_cast<Index>(i)).y());
    fluid.set_state(u0, p0);
    nscd::NscdSettings ns;
    ns.n_threads = 1;
    nscd::GrainSystem grains(2, ns);
    const int glass = grains.laws().add_material({"glass", 2500.0});
    const int nx = static_cast<int>(std::lround(W / s)), ny = static_cast<int>(std::lround((y_hi - y_lo) / s));
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) grains.grains().add(Vec3((i + 0.5) * s, y_lo + (j + 0.5) * s, 0), kD / 2, 2500.0, glass);
    const Vec3 x_first = grains.grains().x[0];
    coupling::CouplingSettings cs;
    cs.fixed_grains = true;
    coupling::CoupledSolver coupled(mesh, fluid, grains, cs);
    coupled.initialize();
    for (int k = 0; k < 50; ++k) coupled.step(0.02);
    REQUIRE((grains.grains().x[0] - x_first).norm() == 0.0);

    PointLocator loc(mesh);
    const double dp = mean_pressure(fluid, loc, W, y1) - mean_pressure(fluid, loc, W, y2);
    const double dp_dyn = dp - kRho * kG * (y2 - y1);
    // For information: the same sum grain by grain, with φ_p from the coupled porosity field.
    const double scale = 3.0 / (4.0 * kD / 2);  // 2D: sphere γ per unit disk thickness
    double integral = 0, drag_sum = 0, phi_min = 1, phi_max = 0, phi_mean = 0;
    const auto& g = grains.grains();
    for (Index p = 0; p < g.size(); ++p) {
      auto w = loc.locate(g.x[p]);
      const double phi = fluid.sample(w.cell, w.bary).phi;
      coupling::DragInput in{kRho, kMu, phi, kD, U / phi, 1, 1};
      integral += scale * law->gamma(in) * (U / phi) / (W * phi);
      phi_min = std::min(phi_min, phi);
      phi_max = std::max(phi_max, phi);
      phi_mean += phi / g.size();
    }
    std::printf("phi at grains: min %.4f max %.4f mean %.4f\n", phi_min, phi_max, phi_mean);
    for (const auto& F : coupled.drag_force()) drag_sum += F.y();
    const double phi_b = 1 - M_PI * kD * kD / 4 / (s * s);
    coupling::DragInput inb{kRho, kMu, phi_b, kD, U / phi_b, 1, 1};
    const double uniform = g.size() * scale * law->gamma(inb) * (U / phi_b) / (W * phi_b);
    std::printf("U = %.3f m/s, %d disks, phi_b %.4f: dp - rho g dy = %.3f Pa; law over the bed %.3f Pa (%+.2f %%); "
                "grain by grain with the sampled phi %.3f Pa; solver drag sum / (W phi_b) %.3f Pa\n",
                U, static_cast<int>(g.size()), phi_b, dp_dyn, uniform, 100 * (dp_dyn / uniform - 1), integral,
                drag_sum / (W * phi_b));
    CHECK(dp_dyn == Approx(uniform).epsilon(0.02));
  }
}
