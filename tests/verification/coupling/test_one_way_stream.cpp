// One-way coupling: a 1 mm glass bead in a uniform stream of water loaded from an HDF5 field
// (XdmfFieldWriter), driven by OneWayCoupling with the dallavalle drag (φ = 1).
//  * horizontal stream U = 0.2 m/s, no gravity, bead at rest: v(t) follows the ODE
//        m dv/dt = γ(|U − v|) (U − v)     (RK4, 4000 steps; within 0.5 % at t = τ/4, τ = m/γ₀ the
//    Stokes-limit relaxation time, where v ≈ U/2)
//    and the bead reaches the stream velocity (|U − v| < 1e-4 U after 15 τ);
//  * vertical upward stream U = 0.3 m/s with gravity: the bead drifts at v = U − w_t, where
//    w_t solves (ρ_p − ρ) V g = γ(w_t) w_t by hand (Newton): v within 0.2 % after 1 s.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "core/output.h"
#include "coupling/one_way_field.h"

using namespace sortflow;

namespace {

const double kRho = 1000.0, kMu = 1e-3, kRhoP = 2500.0, kD = 1e-3;

coupling::OneWayField uniform_field(const Vec3& U, const std::string& tag) {
  const auto dir = std::filesystem::temp_directory_path() / ("sortflow_stream_" + tag + "_" + std::to_string(getpid()));
  Mesh m = make_box_mesh(3, {2, 2, 2}, Vec3(1.0, 1.0, 1.0));
  std::vector<double> u(3 * m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i)
    for (int k = 0; k < 3; ++k) u[3 * i + k] = U[k];
  {
    XdmfFieldWriter w(dir, "stream", m);
    w.write(0.0, {{"velocity", 3, u.data()}});
  }
  auto f = coupling::OneWayField::load(dir / "stream.h5");
  std::filesystem::remove_all(dir);
  return f;
}

double gamma_of(const coupling::DragLaw& law, double w) {
  coupling::DragInput in{kRho, kMu, 1.0, kD, w, 1, 1};
  return law.gamma(in);
}

struct Run {
  double v_tau = 0, v_end = 0;
};

Run run_bead(const coupling::OneWayField& field, const Vec3& g, int axis, double dt, int n_tau, int n_steps) {
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(3, ns);
  grains.laws().add_material({"glass", kRhoP});
  grains.grains().add(Vec3(0.05, 0.05, 0.5), kD / 2, kRhoP, 0);
  coupling::OneWaySettings s;
  s.density = kRho;
  s.viscosity = kMu;
  s.gravity = g;
  coupling::OneWayCoupling one_way(field, grains, s);
  Run r;
  for (int i = 1; i <= n_steps; ++i) {
    one_way.step(dt);
    if (i == n_tau) r.v_tau = grains.grains().v[0][axis];
  }
  REQUIRE(grains.grains().x[0].x() < 1.0);  // still inside the field
  REQUIRE(grains.grains().x[0].y() < 1.0);
  r.v_end = grains.grains().v[0][axis];
  return r;
}

}  // namespace

TEST_CASE("a bead in a uniform one-way stream reaches the stream velocity", "[coupling][one_way]") {
  auto law = coupling::drag_laws().get("dallavalle")({1.0, 1.8});
  const double V = M_PI * kD * kD * kD / 6, m = kRhoP * V;
  const double U = 0.2;
  const double tau = m / gamma_of(*law, 0.0);  // Stokes-limit relaxation time
  const double dt = 1e-4;  // the implicit (backward-Euler) drag lags the ODE by O(dt/τ): 0.1 % at τ/4
  const int n_tau = static_cast<int>(std::round(0.25 * tau / dt));  // mid-approach, v ≈ U/2
  const int n_steps = static_cast<int>(std::ceil(15 * tau / dt));
  auto field = uniform_field(Vec3(U, 0, 0), "h");
  const Run r = run_bead(field, Vec3::Zero(), 0, dt, n_tau, n_steps);
  // RK4 reference of m dv/dt = γ(U − v)(U − v) up to n_tau dt.
  double v = 0, h = n_tau * dt / 4000;
  auto acc = [&](double vv) { return gamma_of(*law, std::abs(U - vv)) * (U - vv) / m; };
  for (int i = 0; i < 4000; ++i) {
    double k1 = acc(v), k2 = acc(v + 0.5 * h * k1), k3 = acc(v + 0.5 * h * k2), k4 = acc(v + h * k3);
    v += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  std::printf("horizontal stream U = %.3f m/s: tau = %.4f s, v(tau/4) = %.6f (ode %.6f, %.3f %%), v(15 tau) = %.8f "
              "(|U - v|/U = %.2e)\n",
              U, tau, r.v_tau, v, 100 * (r.v_tau / v - 1), r.v_end, std::abs(U - r.v_end) / U);
  CHECK(r.v_tau == Approx(v).epsilon(0.005));
  CHECK(std::abs(U - r.v_end) < 1e-4 * U);
}

TEST_CASE("a bead in an upward one-way stream drifts at the stream minus its terminal slip", "[coupling][one_way]") {
  auto law = coupling::drag_laws().get("dallavalle")({1.0, 1.8});
  const double V = M_PI * kD * kD * kD / 6, W = (kRhoP - kRho) * V * 9.81;
  double w = 0.1;  // Newton on γ(w) w = W, derivative by differences
  for (int it = 0; it < 100; ++it) {
    const double f = gamma_of(*law, w) * w - W;
    const double df = (gamma_of(*law, w * (1 + 1e-7)) * w * (1 + 1e-7) - W - f) / (w * 1e-7);
    const double nw = std::max(w - f / df, 0.1 * w);
    if (std::abs(nw - w) < 1e-14 * w) break;
    w = nw;
  }
  const double U = 0.3;
  auto field = uniform_field(Vec3(0, U, 0), "v");
  const Run r = run_bead(field, Vec3(0, -9.81, 0), 1, 1e-3, 1, 1000);
  std::printf("upward stream U = %.3f m/s: hand terminal slip %.6f m/s, bead v = %.6f (U - w = %.6f, %.3f %%)\n", U, w,
              r.v_end, U - w, 100 * (r.v_end / (U - w) - 1));
  CHECK(r.v_end == Approx(U - w).epsilon(0.002));
}
