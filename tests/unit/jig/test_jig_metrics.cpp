// Jig metrics on hand-built grain configurations with values computed by hand.
#include <catch2/catch.hpp>

#include <cmath>

#include "cases/jig/jig_metrics.h"

using namespace sortflow;
using namespace sortflow::jig;

namespace {
void add(GrainSnapshot& g, Vec3 x, double r, double rho, int sp, Vec3 v = Vec3::Zero()) {
  g.position.push_back(x);
  g.velocity.push_back(v);
  g.radius.push_back(r);
  g.density.push_back(rho);
  g.species.push_back(sp);
}
}  // namespace

TEST_CASE("drawer edges: 6 x 2.5 cm then 4 x 5 cm", "[jig]") {
  auto e = drawer_edges();
  REQUIRE(e.size() == 11);
  CHECK(e[6] == Approx(0.15));
  CHECK(e[10] == Approx(0.35));
}

TEST_CASE("layer composition by count and by mass", "[jig]") {
  GrainSnapshot g;
  // Layer [0, 0.025): 2 light (r = 5 mm) + 1 heavy (r = 5 mm); layer [0.025, 0.05): 1 heavy r = 4 mm.
  add(g, {0.1, 0.01, 0.1}, 0.005, 2500, 0);
  add(g, {0.2, 0.02, 0.1}, 0.005, 2500, 0);
  add(g, {0.1, 0.02, 0.2}, 0.005, 3670, 1);
  add(g, {0.1, 0.03, 0.2}, 0.004, 3670, 1);
  add(g, {0.1, 0.50, 0.2}, 0.004, 3670, 1);  // above the top drawer: ignored
  auto l = layer_composition(g, drawer_edges(), 2500, 3670);
  REQUIRE(l.size() == 10);
  CHECK(l[0].n_light == 2);
  CHECK(l[0].n_heavy == 1);
  CHECK(l[0].x_count == Approx(2.0 / 3.0));
  CHECK(l[0].x_mass == Approx(2.0 / 3.0));  // equal radii: volume fraction = number fraction
  CHECK(l[1].x_count == 0.0);
  CHECK(std::isnan(l[2].x_count));
  // Unequal radii: the mass estimate is the volume fraction.
  GrainSnapshot h;
  add(h, {0.1, 0.01, 0.1}, 0.005, 1410, 0);
  add(h, {0.1, 0.01, 0.1}, 0.0055, 2500, 1);
  auto m = layer_composition(h, {0.0, 0.1}, 1410, 2500);
  double v0 = std::pow(0.005, 3), v1 = std::pow(0.0055, 3);
  CHECK(m[0].x_count == 0.5);
  CHECK(m[0].x_mass == Approx(v0 / (v0 + v1)).epsilon(1e-12));
}

TEST_CASE("upper-half density and interior/exterior densities", "[jig]") {
  GrainSnapshot g;
  // Four grains: the two highest are heavy -> rho_sup = 3670.
  add(g, {0.165, 0.01, 0.165}, 0.005, 2500, 0);
  add(g, {0.010, 0.02, 0.010}, 0.005, 2500, 0);
  add(g, {0.165, 0.05, 0.165}, 0.005, 3670, 1);
  add(g, {0.300, 0.06, 0.300}, 0.005, 3670, 1);
  CHECK(upper_half_density(g) == Approx(3670));
  auto ie = interior_exterior(g, 0.33, 0.33, 0.5);
  CHECK(ie.n_int == 2);  // the two at the centre
  CHECK(ie.rho_int == Approx(0.5 * (2500 + 3670)));
  CHECK(ie.rho_ext == Approx(0.5 * (2500 + 3670)));
}

TEST_CASE("kinetic energy per species", "[jig]") {
  GrainSnapshot g;
  add(g, {0, 0, 0}, 0.005, 2500, 0, {0, 2, 0});
  add(g, {0, 0, 0}, 0.005, 3670, 1, {1, 0, 0});
  double v = 4.0 / 3.0 * M_PI * 1.25e-7;
  auto e = kinetic_energy(g);
  CHECK(e[0] == Approx(0.5 * 2500 * v * 4));
  CHECK(e[1] == Approx(0.5 * 3670 * v * 1));
}

TEST_CASE("speed map integrates to the weighted speed-volume sum", "[jig]") {
  GrainSnapshot g;
  add(g, {0.165, 0.05, 0.165}, 0.005, 2500, 0, {0, 0.3, 0});
  SpeedMap map(0.33, 0.33, 66, 66, 0.02);
  map.add(g, 0.5);
  map.add(g, 0.5);
  double cell = (0.33 / 66) * (0.33 / 66), total = 0;
  for (double x : map.values(0)) total += x * cell;
  // ∫ exp(-r²/h²)/(πh²) dA = 1, so the integral is |v| V (times the weights, summing to 1).
  CHECK(total == Approx(0.3 * g.volume(0)).epsilon(1e-3));
  for (double x : map.values(1)) CHECK(x == 0.0);
}

TEST_CASE("Pearson correlation and profile sampling", "[jig]") {
  CHECK(pearson({1, 2, 3}, {2, 4, 6}) == Approx(1.0));
  CHECK(pearson({1, 2, 3}, {3, 2, 1}) == Approx(-1.0));
  CHECK(pearson({1, 2, 3, 4}, {1, 3, 2, 4}) == Approx(0.8));
  CHECK(std::isnan(pearson({1}, {1})));
  std::vector<Layer> layers(2);
  layers[0] = {0.0, 0.1, 0, 0, 0, 0, 0.2, 0.2};
  layers[1] = {0.1, 0.2, 0, 0, 0, 0, 0.9, 0.9};
  auto p = profile_at(layers, {0.05, 0.15, 0.5});
  CHECK(p[0] == 0.2);
  CHECK(p[1] == 0.9);
  CHECK(std::isnan(p[2]));
}
