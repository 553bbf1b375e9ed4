// Drag laws against hand computations (values worked out below from the formulas in
// drag_law.h), the Stokes limit and the registry.
#include <catch2/catch.hpp>

#include <cmath>

#include "coupling/drag_law.h"

using namespace sortflow::coupling;

TEST_CASE("dallavalle by hand", "[drag]") {
  auto law = drag_laws().get("dallavalle")({1.0, 1.8});
  DragInput in{1000, 1e-3, 0.6, 0.01, 0.1, 1, 1};
  // s = 0.63 sqrt(0.1) + 4.8 sqrt(1e-3 / (1000 * 0.01 * 0.6)) = 0.199223 + 0.0619677
  double s = 0.63 * std::sqrt(0.1) + 4.8 * std::sqrt(1e-3 / 6.0);
  double g = std::pow(0.6, -1.8) * M_PI * 1e-4 / 4 * 500 * s * s;
  CHECK(law->gamma(in) == Approx(g).epsilon(1e-14));
  CHECK(g == Approx(0.006719).epsilon(1e-3));  // 2.508 * 7.854e-5 * 500 * 0.06822
  // Same as the C_D form: γ = φ^-β ½ρA C_D |w|, C_D = (0.63 + 4.8/√Re)², Re = φρd|w|/μ = 600.
  double cd = std::pow(0.63 + 4.8 / std::sqrt(600.0), 2);
  CHECK(law->gamma(in) == Approx(std::pow(0.6, -1.8) * 0.5 * 1000 * M_PI * 1e-4 / 4 * cd * 0.1).epsilon(1e-12));
  // Multiplier and exponent.
  auto law2 = drag_laws().get("dallavalle")({2.0, 3.0});
  CHECK(law2->gamma(in) == Approx(2.0 * g * std::pow(0.6, -1.2)).epsilon(1e-12));
}

TEST_CASE("drag laws are finite in the Stokes limit", "[drag]") {
  DragInput in{1000, 1e-3, 1.0, 1e-3, 0.0, 1, 1};
  for (const auto& name : drag_laws().names()) {
    auto law = drag_laws().get(name)({1.0, 1.8});
    double g = law->gamma(in);
    INFO(name);
    CHECK(std::isfinite(g));
    CHECK(g > 0);
  }
  // Hölzer–Sommerfeld for a sphere at Re → 0: C_D → 24/Re, γ → 3π μ d (Stokes).
  auto hs = drag_laws().get("holzer_sommerfeld")({1.0, 1.8});
  in.slip = 1e-9;
  CHECK(hs->gamma(in) == Approx(3 * M_PI * 1e-3 * 1e-3).epsilon(1e-3));
}

TEST_CASE("difelice by hand", "[drag]") {
  auto law = drag_laws().get("difelice")({1.0, 1.8});
  DragInput in{1.225, 1.79e-5, 0.9, 0.005, 2.0, 1, 1};
  double re = 0.9 * 1.225 * 0.005 * 2.0 / 1.79e-5;  // 615.92
  CHECK(particle_reynolds(in) == Approx(re));
  double chi = 3.7 - 0.65 * std::exp(-0.5 * std::pow(1.5 - std::log10(re), 2));
  CHECK(difelice_chi(re) == Approx(chi));
  double cd = std::pow(0.63 + 4.8 / std::sqrt(re), 2);
  double g = 0.5 * 1.225 * M_PI * 0.005 * 0.005 / 4 * cd * 2.0 * std::pow(0.9, 1 - chi);
  CHECK(law->gamma(in) == Approx(g).epsilon(1e-12));
  CHECK(difelice_chi(31.6227766) == Approx(3.05));  // log10 Re = 1.5: χ = 3.7 − 0.65
}

TEST_CASE("holzer_sommerfeld by hand for a non-spherical grain", "[drag]") {
  double re = 100, phs = 0.8, phc = 0.7;
  double cd = 8 / (re * std::sqrt(phc)) + 16 / (re * std::sqrt(phs)) + 3 / (std::sqrt(re) * std::pow(phs, 0.75)) +
              0.42 * std::pow(10.0, 0.4 * std::pow(-std::log10(phs), 0.2)) / phc;
  CHECK(holzer_sommerfeld_cd(re, phs, phc) == Approx(cd));
  CHECK(cd == Approx(1.698).epsilon(1e-3));  // 0.0956 + 0.1789 + 0.3547 + 1.0688
  // Sphere: 24/Re + 3/√Re + 0.42.
  CHECK(holzer_sommerfeld_cd(re, 1, 1) == Approx(0.24 + 0.3 + 0.42));
  auto law = drag_laws().get("holzer_sommerfeld")({1.5, 1.8});
  DragInput in{1.225, 1.79e-5, 1.0, 0.005, 0.0, phs, phc};
  in.slip = re * 1.79e-5 / (1.225 * 0.005);
  double area = M_PI * 0.005 * 0.005 / (4 * phc);
  CHECK(law->gamma(in) == Approx(1.5 * 0.5 * 1.225 * area * cd * in.slip).epsilon(1e-12));
}

TEST_CASE("unknown drag law names the valid ones", "[drag]") {
  CHECK_THROWS_WITH(drag_laws().get("stokes"), Catch::Contains("dallavalle"));
}
