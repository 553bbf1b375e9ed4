// Porosity projection: volume conservation to 1e-12 relative (unclamped), clamping count,
// spreading conserves totals (momentum exchange), walking by grain id survives reordering.
#include <catch2/catch.hpp>

#include <random>

#include "coupling/porosity_projection.h"

using namespace sortflow;
using namespace sortflow::coupling;

TEST_CASE("porosity conserves grain volume and spreading conserves totals", "[porosity]") {
  for (int dim : {2, 3}) {
    Mesh m = dim == 2 ? make_box_mesh(2, {10, 12, 0}, Vec3(0.1, 0.12, 0)) : make_box_mesh(3, {6, 7, 5}, Vec3(0.06, 0.07, 0.05));
    PointLocator loc(m);
    PorosityProjection proj(m, loc, 0.3);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Vec3> x;
    std::vector<double> vol;
    std::vector<Vec3> force;
    std::vector<Index> ids;
    double total = 0;
    Vec3 ftot = Vec3::Zero();
    for (int p = 0; p < 300; ++p) {
      x.emplace_back(0.1 * u(rng) * (dim == 2 ? 1 : 0.6), 0.12 * u(rng) * (dim == 2 ? 1 : 7.0 / 12), dim == 3 ? 0.05 * u(rng) : 0.0);
      double r = 0.0005 + 0.0003 * u(rng);
      vol.push_back(dim == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r);
      total += vol.back();
      force.emplace_back(u(rng) - 0.5, u(rng), dim == 3 ? u(rng) : 0.0);
      ftot += force.back();
      ids.push_back(p);
    }
    proj.locate(x, ids);
    CHECK(proj.n_outside() == 0);
    auto phi = proj.porosity(vol);
    CHECK(std::abs(proj.unclamped_solid_volume() - total) <= 1e-12 * total);
    double s = 0;
    for (std::size_t i = 0; i < phi.size(); ++i) s += m.nodal_volume()[i] * (1 - phi[i]);
    CHECK(std::abs(s - total) <= 1e-12 * total);  // nothing clamped here
    CHECK(proj.n_clamped() == 0);
    auto f = proj.spread(force);
    Vec3 back = Vec3::Zero();
    for (std::size_t i = 0; i < f.size(); ++i) back += f[i] * m.nodal_volume()[i];
    CHECK((back - ftot).norm() <= 1e-12 * ftot.norm());
  }
}

TEST_CASE("dense spots are clamped to the floor and counted", "[porosity]") {
  Mesh m = make_box_mesh(3, {2, 2, 2}, Vec3(0.02, 0.02, 0.02));
  PointLocator loc(m);
  PorosityProjection proj(m, loc, 0.3);
  std::vector<Vec3> x(50, Vec3(0.0101, 0.0101, 0.0101));
  std::vector<double> vol(50, 4.0 / 3.0 * M_PI * 1.25e-7);  // 50 beads of 5 mm radius
  proj.locate(x, {});
  auto phi = proj.porosity(vol);
  CHECK(proj.n_clamped() > 0);
  for (double p : phi) {
    CHECK(p >= 0.3);
    CHECK(p <= 1.0);
  }
}

TEST_CASE("grains outside the mesh are counted; locations follow ids", "[porosity]") {
  Mesh m = make_box_mesh(2, {4, 4, 0}, Vec3(1, 1, 0));
  PointLocator loc(m);
  PorosityProjection proj(m, loc);
  proj.locate({Vec3(0.5, 0.5, 0), Vec3(2, 2, 0), Vec3(0.1, 0.9, 0)}, {7, 3, 5});
  CHECK(proj.n_outside() == 1);
  // Reordered grains (same ids) are found again, walking from their cells.
  proj.locate({Vec3(0.12, 0.88, 0), Vec3(0.52, 0.49, 0)}, {5, 7});
  CHECK(proj.n_outside() == 0);
  CHECK(proj.locations()[0].found());
}

TEST_CASE("2D sphere-equivalent solid fraction maps densest packings", "[porosity]") {
  Mesh m = make_box_mesh(2, {1, 1, 0}, Vec3(1, 1, 0));
  PointLocator loc(m);
  PorosityProjection proj(m, loc, 0.01, true);
  // One "grain" at each node with the volume that gives ε₂ = π/(2√3) at every node.
  std::vector<Vec3> x;
  std::vector<double> v;
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    x.push_back(m.node(i) * 0.999999 + Vec3(0.5, 0.5, 0) * 1e-6);
    v.push_back(M_PI / (2 * std::sqrt(3.0)) * m.nodal_volume()[i]);
  }
  proj.locate(x, {});
  auto phi = proj.porosity(v);
  for (double p : phi) CHECK(1 - p == Approx(M_PI / (3 * std::sqrt(2.0))).epsilon(1e-4));
}
