// The implicit drag (coupling/implicit_drag.h, docs/MODEL.md §3.3) against hand computations:
//  * one glass bead (d = 1 mm, ρ_p = 2500) in water at φ = 0.8 with the dallavalle law written
//    out here, γ(s) = φ^(−β) (π d²/4) (ρ/2) (0.63 √s + 4.8 √(μ/(ρ d φ)))²: the five fixed-point
//    passes by hand (to 1e-14), within 1e-8 of the converged fixed point γ = γ(|w̃|/(1 + γΔt/m)),
//    γ̃ = γ/(1 + γΔt/m) and F = γ̃ w;
//  * the Stokes regime: at |w| = 0 dallavalle is γ = 2.88 π μ d φ^(−β−1) (0.96 × Stokes' 3πμd
//    at φ = 1), and a fixed grain (m → ∞) keeps γ̃ = γ;
//  * the 2D disk scaling 3/(4r), the porosity floor, and the stiff limit γ̃ < m/Δt;
//  * shapes: holzer_sommerfeld with φ_s, φ_⊥ < 1 gives a larger drag than the sphere of the
//    same volume (every term of C_D and the area π d²/(4 φ_⊥) grow as φ_s, φ_⊥ drop), and the
//    one-way coupling now passes the shape of each grain's material to the law.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "coupling/implicit_drag.h"
#include "coupling/one_way_field.h"

using namespace sortflow;
using namespace sortflow::coupling;

namespace {

const double kRho = 1000.0, kMu = 1e-3, kD = 1e-3, kRhoP = 2500.0, kBeta = 1.8;

/// dallavalle written out (drag_law.h): γ in kg/s for a sphere of diameter d.
double dallavalle(double slip, double phi, double d) {
  const double s = 0.63 * std::sqrt(slip) + 4.8 * std::sqrt(kMu / (kRho * d * phi));
  return std::pow(phi, -kBeta) * (M_PI * d * d / 4.0) * (kRho / 2.0) * s * s;
}

ImplicitDragSettings water(const std::string& law, int dim = 3) {
  ImplicitDragSettings s;
  s.law = law;
  s.drag = {1.0, kBeta};
  s.density = kRho;
  s.viscosity = kMu;
  s.dim = dim;
  s.porosity_floor = 0.3;
  return s;
}

}  // namespace

TEST_CASE("implicit drag on one grain by hand (dallavalle)", "[drag][implicit]") {
  const ImplicitDrag drag(water("dallavalle"));
  const double m = kRhoP * M_PI * kD * kD * kD / 6.0, dt = 1e-3, phi = 0.8;
  const DragGrain bead{kD / 2, 0, 1.0 / m};
  const Vec3 w(0.03, -0.04, 0.0);  // drag-free slip, |w̃| = 0.05 m/s
  const double s = w.norm();
  // The law itself.
  CHECK(drag.law_gamma(bead, s, phi) == Approx(dallavalle(s, phi, kD)).epsilon(1e-14));
  // Five passes of γ ← γ(|w̃|/(1 + γΔt/m)) from γ(|w̃|).
  double g = dallavalle(s, phi, kD);
  for (int pass = 1; pass < 5; ++pass) g = dallavalle(s / (1.0 + g * dt / m), phi, kD);
  double g_conv = g;  // the fixed point itself (a contraction: 200 more passes)
  for (int pass = 0; pass < 200; ++pass) g_conv = dallavalle(s / (1.0 + g_conv * dt / m), phi, kD);
  const double gt = drag.coefficient(bead, s, phi, dt);
  std::printf("implicit drag: gamma = %.10e (5 passes), %.10e (converged), gamma~ = %.10e kg/s\n",
              g, g_conv, gt);
  CHECK(gt == Approx(g / (1.0 + g * dt / m)).epsilon(1e-14));
  CHECK(gt == Approx(g_conv / (1.0 + g_conv * dt / m)).epsilon(1e-8));
  CHECK(g == Approx(5.55518e-5).epsilon(1e-5));  // by hand: γ Δt/m = 0.0424, γ̃ = 5.329e-5
  CHECK(gt == Approx(5.32902e-5).epsilon(1e-5));
  // F = γ̃ w, both forms.
  const Vec3 f = drag.force(bead, w, phi, dt);
  CHECK((f - gt * w).norm() <= 1e-15 * f.norm());
  CHECK((ImplicitDrag::force(gt, w) - gt * w).norm() == 0.0);
}

TEST_CASE("implicit drag in the Stokes regime and its limits", "[drag][implicit]") {
  const ImplicitDrag drag(water("dallavalle"));
  const double phi = 0.8;
  const DragGrain fixed{kD / 2, 0, 0.0};  // m → ∞
  // |w| → 0: (4.8)² μ/(ρ d φ) · φ^(−β) π d²/4 · ρ/2 = 2.88 π μ d φ^(−β−1).
  const double stokes = 2.88 * M_PI * kMu * kD * std::pow(phi, -kBeta - 1.0);
  CHECK(drag.coefficient(fixed, 0.0, phi, 1e-3) == Approx(stokes).epsilon(1e-12));
  CHECK(drag.coefficient(fixed, 0.0, 1.0, 1e-3) ==
        Approx(0.96 * 3.0 * M_PI * kMu * kD).epsilon(1e-12));
  // A fixed grain keeps the law's γ at any slip.
  CHECK(drag.coefficient(fixed, 0.2, phi, 1e-3) == drag.law_gamma(fixed, 0.2, phi));
  // The porosity floor 0.3.
  CHECK(drag.law_gamma(fixed, 0.1, 0.1) == drag.law_gamma(fixed, 0.1, 0.3));
  // 2D: the sphere coefficient per unit disk thickness, × 3/(4r).
  const ImplicitDrag drag2(water("dallavalle", 2));
  CHECK(drag2.law_gamma(fixed, 0.1, phi) ==
        Approx(drag.law_gamma(fixed, 0.1, phi) * 3.0 / (4.0 * kD / 2)).epsilon(1e-14));
  // Stiff drag (a 10 µm grain over a long step): γ̃ < m/Δt, close to it.
  const double d = 1e-5, m = kRhoP * M_PI * d * d * d / 6.0, dt = 1e-2;
  const DragGrain dust{d / 2, 0, 1.0 / m};
  const double gt = drag.coefficient(dust, 0.01, 1.0, dt);
  CHECK(gt < m / dt);
  CHECK(gt > 0.99 * m / dt);
}

TEST_CASE("shapes raise the holzer_sommerfeld drag, on the one-way path too",
          "[drag][implicit][one_way]") {
  // Direction from the formula: for φ_s, φ_⊥ < 1 each term of
  //   C_D = 8/(Re √φ_⊥) + 16/(Re √φ_s) + 3/(√Re φ_s^¾) + 0.42·10^(0.4 (−log₁₀ φ_s)^0.2)/φ_⊥
  // and the area π d²/(4 φ_⊥) exceed the sphere's (1, 1), at the same Re (same volume, d).
  const GrainShape flake{0.8, 0.7};
  auto settings = water("holzer_sommerfeld");
  settings.density = 1.225;  // air, as the sorter
  settings.viscosity = 1.79e-5;
  settings.shapes = {GrainShape{}, flake};
  const ImplicitDrag drag(settings);
  const double d = 5e-3, m = 1200.0 * M_PI * d * d * d / 6.0, dt = 1e-4;
  const DragGrain sphere{d / 2, 0, 1.0 / m}, shaped{d / 2, 1, 1.0 / m}, beyond{d / 2, 7, 1.0 / m};
  for (double slip : {0.0, 0.1, 2.0, 20.0}) {
    INFO("slip " << slip);
    CHECK(drag.law_gamma(shaped, slip, 1.0) > drag.law_gamma(sphere, slip, 1.0));
    CHECK(drag.coefficient(shaped, slip, 1.0, dt) > drag.coefficient(sphere, slip, 1.0, dt));
    CHECK(drag.law_gamma(beyond, slip, 1.0) ==
          drag.law_gamma(sphere, slip, 1.0));  // not listed: a sphere
  }
  // The law sees the material's shape.
  auto law = drag_laws().get("holzer_sommerfeld")({1.0, kBeta});
  DragInput in{1.225, 1.79e-5, 1.0, d, 2.0, flake.sphericity, flake.crosswise_sphericity};
  CHECK(drag.law_gamma(shaped, 2.0, 1.0) == law->gamma(in));

  // One way: two grains of the same volume at rest in a uniform 10 m/s air stream, no gravity;
  // the flake (material 1) is pushed harder, and each drag is the component's γ̃ w.
  Mesh mesh = make_box_mesh(3, {2, 2, 2}, Vec3(1.0, 1.0, 1.0));
  const Vec3 U(10.0, 0.0, 0.0);
  OneWayField field(mesh, std::vector<Vec3>(mesh.n_nodes(), U));
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(3, ns);
  grains.laws().add_material({"sphere", 1200.0});
  grains.laws().add_material({"flake", 1200.0});
  grains.grains().add(Vec3(0.3, 0.3, 0.3), d / 2, 1200.0, 0);
  grains.grains().add(Vec3(0.7, 0.7, 0.7), d / 2, 1200.0, 1);
  OneWaySettings ow;
  ow.drag_law = "holzer_sommerfeld";
  ow.gravity = Vec3::Zero();
  ow.shapes = settings.shapes;
  OneWayCoupling one_way(field, grains, ow);
  one_way.step(dt);
  const Vec3 f_sphere = one_way.drag_force()[0], f_flake = one_way.drag_force()[1];
  std::printf(
      "one-way holzer_sommerfeld at 10 m/s: |F| sphere %.6e N, flake (0.8, 0.7) %.6e N (x%.3f)\n",
      f_sphere.norm(), f_flake.norm(), f_flake.norm() / f_sphere.norm());
  // By hand at Re = ρ d |U|/μ ≈ 3420 (the implicit reduction, γΔt/m ≈ 7e-5, aside): C_D 1.14
  // against 0.48 and the area / 0.7, so the flake's drag is 3.4 times the sphere's.
  const double re = 1.225 * d * 10.0 / 1.79e-5;
  const double ratio =
      holzer_sommerfeld_cd(re, 0.8, 0.7) / holzer_sommerfeld_cd(re, 1.0, 1.0) / 0.7;
  CHECK(ratio == Approx(3.40).epsilon(1e-2));
  CHECK(f_flake.x() / f_sphere.x() == Approx(ratio).epsilon(1e-3));
  CHECK((f_sphere - drag.force(sphere, U, 1.0, dt)).norm() <= 1e-12 * f_sphere.norm());
  CHECK((f_flake - drag.force(shaped, U, 1.0, dt)).norm() <= 1e-12 * f_flake.norm());
  // Without shapes the one-way path treats both as spheres (the former behaviour).
  nscd::GrainSystem grains2(3, ns);
  grains2.laws().add_material({"sphere", 1200.0});
  grains2.laws().add_material({"flake", 1200.0});
  grains2.grains().add(Vec3(0.3, 0.3, 0.3), d / 2, 1200.0, 0);
  grains2.grains().add(Vec3(0.7, 0.7, 0.7), d / 2, 1200.0, 1);
  ow.shapes.clear();
  OneWayCoupling round(field, grains2, ow);
  round.step(dt);
  CHECK(round.drag_force()[1].x() == Approx(round.drag_force()[0].x()).epsilon(1e-12));
}
