// One-way coupling with a rigid cluster (issue 17): a glass cylinder 3 × 9 mm (7 spheres,
// cylinder_members) released at rest in a uniform horizontal stream of water U = 0.2 m/s (no
// gravity), driven by OneWayCoupling with the holzer_sommerfeld drag, relaxes to the stream with
// its drag law's relaxation
//     m dv/dt = γ(|U − v|) (U − v),   γ(s) = holzer_sommerfeld(ρ, μ, φ = 1, d_eq, s, ψ, φ⊥),
// m = ρ_p V (the union's volume), d_eq its volume-equivalent diameter, ψ its Wadell sphericity,
// φ⊥ = (π d_eq²/4) / A⊥(U) with A⊥ the exact projected area of the members normal to the stream
// (projected_area), computed here independently of the shape's table. The drag acts at the
// centre of mass (no torque), so the cylinder keeps its orientation and φ⊥ is constant. Two
// orientations: end-on (long axis along U) and broadside (U across the axis); the body axes are
// nodes of the shape's A⊥ table, where it holds the exact value.
// Tolerances, stated before the runs (as for the sphere in test_one_way_stream.cpp): the
// velocity at t = τ/4 (τ = m/γ(U), mid-approach) within 0.5 % of an RK4 solution of the ODE
// (4000 steps): the implicit (backward-Euler) drag lags the ODE by O(Δt/τ), Δt = τ/500 here, so
// ~0.2 %; the stream reached after 15 τ₀ (τ₀ = m/γ(0), the slowest relaxation): |U − v| < 1e-4 U;
// the velocity stays along U (|v_y|, |v_z| < 1e-12 U) and the orientation unchanged (< 1e-12 rad).
// And the broadside cylinder, with the larger shadow, relaxes faster than the end-on one.
#include <catch2/catch.hpp>

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/rigid_rotation.h"
#include "core/output.h"
#include "coupling/one_way_field.h"

using namespace sortflow;

namespace {

const double kRho = 1000.0, kMu = 1e-3, kRhoP = 2500.0, kU = 0.2;

coupling::OneWayField uniform_field(const Vec3& U, const std::string& tag) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("sortflow_cluster_stream_" + tag + "_" + std::to_string(getpid()));
  Mesh m = make_box_mesh(3, {6, 2, 2}, Vec3(30.0, 1.0, 1.0));  // 15 tau0 (~45 s) of drift: ~10 m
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

struct Relaxation {
  double v_tau = 0, v_ode = 0, v_end = 0, tau = 0, tau0 = 0, cross = 0, turn = 0, phi_perp = 0;
};

/// The cylinder with body axis `axis` (0: long axis) along the stream +x.
Relaxation relax(const nscd::ClusterShape& shape, int axis) {
  auto law = coupling::drag_laws().get("holzer_sommerfeld")({1.0, 1.8});
  // body -> world: body `axis` onto world x
  const Eigen::Quaterniond q =
      axis == 0 ? Eigen::Quaterniond::Identity()
                : Eigen::Quaterniond::FromTwoVectors(Vec3::Unit(axis), Vec3::UnitX());
  nscd::Members body;
  for (Index k = 0; k < shape.size(); ++k) body.push_back({shape.offsets[k], shape.radii[k]});
  Relaxation r;
  const double d = shape.equivalent_diameter, m = kRhoP * shape.volume;
  r.phi_perp = (M_PI * d * d / 4) / nscd::projected_area(body, Vec3::Unit(axis));
  auto gamma = [&](double s) {
    return law->gamma(coupling::DragInput{kRho, kMu, 1.0, d, s, shape.sphericity, r.phi_perp});
  };
  r.tau = m / gamma(kU);
  r.tau0 = m / gamma(1e-12);
  const double dt = r.tau / 500;
  const int n_tau = 125, n_steps = static_cast<int>(std::ceil(15 * r.tau0 / dt));
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(3, ns);
  grains.laws().add_material({"glass", kRhoP});
  grains.add_cluster(Vec3(0.05, 0.5, 0.5), q, grains.add_shape(shape), kRhoP, 0);
  auto field = uniform_field(Vec3(kU, 0, 0), std::to_string(axis));
  coupling::OneWaySettings s;
  s.drag_law = "holzer_sommerfeld";
  s.density = kRho;
  s.viscosity = kMu;
  s.gravity = Vec3::Zero();
  coupling::OneWayCoupling one_way(field, grains, s);
  for (int i = 1; i <= n_steps; ++i) {
    one_way.step(dt);
    if (i == n_tau) r.v_tau = grains.grains().v[0].x();
  }
  REQUIRE(grains.grains().x[0].x() < 30.0);  // still inside the field
  const Vec3 v = grains.grains().v[0];
  r.v_end = v.x();
  r.cross = std::max(std::abs(v.y()), std::abs(v.z()));
  r.turn = nscd::rotation_vector(q.conjugate() * grains.grains().q[0]).norm();
  // RK4 reference up to n_tau dt
  double u = 0;
  const double h = n_tau * dt / 4000;
  auto acc = [&](double vv) { return gamma(std::abs(kU - vv)) * (kU - vv) / m; };
  for (int i = 0; i < 4000; ++i) {
    const double k1 = acc(u), k2 = acc(u + 0.5 * h * k1), k3 = acc(u + 0.5 * h * k2),
                 k4 = acc(u + h * k3);
    u += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  r.v_ode = u;
  return r;
}

}  // namespace

TEST_CASE("a cluster in a uniform one-way stream relaxes with its drag law",
          "[coupling][one_way][cluster]") {
  const nscd::ClusterShape cyl =
      nscd::make_cluster_shape("cylinder", nscd::cylinder_members(9e-3, 3e-3, 7));
  Relaxation by_axis[2];
  for (int k = 0; k < 2; ++k) {
    const int axis = k == 0 ? 0 : 1;
    const Relaxation r = relax(cyl, axis);
    by_axis[k] = r;
    std::printf(
        "cylinder %s: psi %.4f, phi_perp %.4f, tau %.4f s, tau0 %.4f s, v(tau/4) = %.6f (ode %.6f, "
        "%.3f %%), "
        "v(15 tau0) = %.8f (|U - v|/U = %.2e), crosswise %.1e, turned %.1e rad\n",
        k == 0 ? "end-on   " : "broadside", cyl.sphericity, r.phi_perp, r.tau, r.tau0, r.v_tau,
        r.v_ode, 100 * (r.v_tau / r.v_ode - 1), r.v_end, std::abs(kU - r.v_end) / kU, r.cross,
        r.turn);
    CHECK(r.v_tau == Approx(r.v_ode).epsilon(0.005));
    CHECK(std::abs(kU - r.v_end) < 1e-4 * kU);
    CHECK(r.cross < 1e-12 * kU);
    CHECK(r.turn < 1e-12);
  }
  CHECK(by_axis[1].phi_perp < by_axis[0].phi_perp);  // broadside: the larger shadow
  CHECK(by_axis[1].tau < by_axis[0].tau);
}
