// Nozzle exit conditions from the supply pressure (fluid_fem/nozzle_exit.h) against hand values,
// and the [jet] keys (fluid_fem/jet_keys.h): what a case imposes, and the input checks.
//
// Hand values. Air γ = 1.4, R = 287 J/(kg K); T₀ = T_a = 293.15 K, p_a = 101325 Pa, d_e = 2 mm
// (A_e = π d_e²/4 = 3.14159e-6 m²); ρ_a = p_a/(R T_a) = 101325/(287 · 293.15) = 1.20433 kg/m³.
// Critical ratio (p₀/p)* = 1.2^3.5 = 1.89293 (isentropic tables: p*/p₀ = 0.52828).
//
// 0.75 bar: p₀/p_a = 176325/101325 = 1.74019 < 1.893: subsonic, p_e = p_a.
//   (p₀/p_a)^(1/3.5) = 1.17150, M² = 5 (1.17150 − 1) = 0.85750, M_e = 0.92601
//   (tables: p/p₀ = 1/1.74019 = 0.57465 lies between M = 0.92 (0.57848) and M = 0.93 (0.57211));
//   T_e = 293.15/1.17150 = 250.235 K, ρ_e = 101325/(287 · 250.235) = 1.41087 kg/m³,
//   a_e = √(1.4 · 287 · 250.235) = 317.09 m/s, U_e = 0.92601 · 317.09 = 293.63 m/s,
//   ṁ = 1.41087 · 293.63 · 3.14159e-6 = 1.30146e-3 kg/s, J = ṁ U_e = 0.38214 N,
//   U_eq = U_e = 293.63 m/s, d_eq = d_e √(ρ_e/ρ_a) = 2 mm · √(1.41087/1.20433) = 2.16472 mm.
// 1.0 bar: p₀/p_a = 201325/101325 = 1.98692 ≥ 1.893: choked, M_e = 1.
//   T_e = 293.15/1.2 = 244.292 K, p_e = 201325/1.89293 = 106356 Pa,
//   ρ_e = 106356/(287 · 244.292) = 1.51696 kg/m³, U_e = √(1.4 · 287 · 244.292) = 313.30 m/s,
//   ṁ = 1.51696 · 313.30 · 3.14159e-6 = 1.49308e-3 kg/s,
//   J = ṁ U_e + (106356 − 101325) A_e = 0.467781 + 0.015805 = 0.48359 N,
//   U_eq = J/ṁ = 323.89 m/s, A_eq = ṁ/(ρ_a U_eq) = 3.8277e-6 m², d_eq = 2.20764 mm.
// 1.25 bar: p₀/p_a = 226325/101325 = 2.23365: choked, T_e = 244.292 K, U_e = 313.30 m/s,
//   p_e = 226325/1.89293 = 119563 Pa, ρ_e = 1.70533 kg/m³, ṁ = 1.67848e-3 kg/s,
//   J = 0.525868 + 18238 · 3.14159e-6 = 0.58316 N, U_eq = 347.44 m/s, d_eq = 2.25998 mm.
// Tolerance: the hand values carry 5-6 significant figures: relative 2e-4 (U_e, ṁ, J: the last
// figure of products of rounded factors), 1e-4 for ratios given to 6 figures.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/case_file.h"
#include "core/case_mesh.h"
#include "core/input_error.h"
#include "fluid_fem/fluid_keys.h"
#include "fluid_fem/jet_keys.h"
#include "fluid_fem/nozzle_exit.h"

using namespace sortflow;
using namespace sortflow::fluid;

namespace {

NozzleExit at(double gauge_pa) {
  NozzleSupply s;
  s.supply_pressure = gauge_pa;
  s.exit_diameter = 2e-3;
  return nozzle_exit(s);
}

}  // namespace

TEST_CASE("nozzle exit: critical ratio, ambient air", "[unit][jet]") {
  CHECK(critical_pressure_ratio() == Approx(1.89293).epsilon(1e-5));
  CHECK(at(1e5).ambient_density == Approx(1.20433).epsilon(1e-5));
  // Sutherland at 293.15 K: 1.716e-5 (293.15/273.15)^1.5 (383.55/403.55) = 1.81332e-5 Pa s
  CHECK(air_viscosity(293.15) == Approx(1.81332e-5).epsilon(1e-5));
}

TEST_CASE("nozzle exit: 0.75 bar is subsonic", "[unit][jet]") {
  const NozzleExit e = at(0.75e5);
  CHECK_FALSE(e.choked);
  CHECK(e.pressure_ratio == Approx(1.74019).epsilon(1e-5));
  CHECK(e.mach == Approx(0.92601).epsilon(1e-4));
  CHECK(e.temperature == Approx(250.235).epsilon(1e-5));
  CHECK(e.pressure == Approx(101325.0).epsilon(1e-12));
  CHECK(e.density == Approx(1.41087).epsilon(1e-4));
  CHECK(e.velocity == Approx(293.63).epsilon(2e-4));
  CHECK(e.mass_flow == Approx(1.30146e-3).epsilon(2e-4));
  CHECK(e.momentum_flux == Approx(0.38214).epsilon(2e-4));
  CHECK(e.equivalent_velocity == Approx(293.63).epsilon(2e-4));
  CHECK(e.equivalent_diameter == Approx(2.16472e-3).epsilon(1e-4));
}

TEST_CASE("nozzle exit: 1.0 and 1.25 bar are choked (notional nozzle)", "[unit][jet]") {
  const NozzleExit e = at(1.0e5);
  CHECK(e.choked);
  CHECK(e.pressure_ratio == Approx(1.98692).epsilon(1e-5));
  CHECK(e.mach == 1.0);
  CHECK(e.temperature == Approx(244.292).epsilon(1e-5));
  CHECK(e.pressure == Approx(106356.0).epsilon(1e-5));
  CHECK(e.density == Approx(1.51696).epsilon(1e-4));
  CHECK(e.velocity == Approx(313.30).epsilon(2e-4));
  CHECK(e.mass_flow == Approx(1.49308e-3).epsilon(2e-4));
  CHECK(e.momentum_flux == Approx(0.48359).epsilon(2e-4));
  CHECK(e.equivalent_velocity == Approx(323.89).epsilon(2e-4));
  CHECK(e.equivalent_diameter == Approx(2.20764e-3).epsilon(1e-4));

  const NozzleExit f = at(1.25e5);
  CHECK(f.choked);
  CHECK(f.pressure_ratio == Approx(2.23365).epsilon(1e-5));
  CHECK(f.velocity == Approx(313.30).epsilon(2e-4));
  CHECK(f.pressure == Approx(119563.0).epsilon(1e-5));
  CHECK(f.density == Approx(1.70533).epsilon(1e-4));
  CHECK(f.mass_flow == Approx(1.67848e-3).epsilon(2e-4));
  CHECK(f.momentum_flux == Approx(0.58316).epsilon(2e-4));
  CHECK(f.equivalent_velocity == Approx(347.44).epsilon(2e-4));
  CHECK(f.equivalent_diameter == Approx(2.25998e-3).epsilon(1e-4));
  // the equivalent jet carries the momentum flux and the mass flow of the real one
  for (const NozzleExit& x : {e, f}) {
    CHECK(x.ambient_density * x.equivalent_velocity * x.equivalent_area ==
          Approx(x.mass_flow).epsilon(1e-12));
    CHECK(x.ambient_density * x.equivalent_velocity * x.equivalent_velocity * x.equivalent_area ==
          Approx(x.momentum_flux).epsilon(1e-12));
  }
}

TEST_CASE("nozzle exit: subsonic limit is Thring and Newby's diameter", "[unit][jet]") {
  // p_e = p_a: U_eq = U_e and d_eq = d_e sqrt(rho_e/rho_a) exactly (round-off: 1e-12), also with
  // T_a != T0 (rho_a from T_a) and a low supply (M_e = 0.3).
  for (double ps : {0.05e5, 0.3e5, 0.75e5, 0.85e5}) {
    NozzleSupply s;
    s.supply_pressure = ps;
    s.exit_diameter = 3e-3;
    s.ambient_temperature = 283.15;
    const NozzleExit e = nozzle_exit(s);
    REQUIRE_FALSE(e.choked);
    CHECK(e.equivalent_velocity == Approx(e.velocity).epsilon(1e-12));
    CHECK(e.equivalent_diameter ==
          Approx(3e-3 * std::sqrt(e.density / e.ambient_density)).epsilon(1e-12));
  }
}

TEST_CASE("nozzle exit: continuous at the choking point", "[unit][jet]") {
  // p_s* = (1.89293 − 1) p_a = 90476 Pa. Just below and above (±1e-6 relative in p_s) every
  // output differs by O(1e-6) relative at most (dM/dp_s is finite, as is dp_e/dp_s): 1e-5.
  const double ps = (critical_pressure_ratio() - 1.0) * 101325.0;
  const NozzleExit lo = at(ps * (1 - 1e-6)), hi = at(ps * (1 + 1e-6));
  REQUIRE_FALSE(lo.choked);
  REQUIRE(hi.choked);
  CHECK(lo.mach == Approx(hi.mach).epsilon(1e-5));
  CHECK(lo.pressure == Approx(hi.pressure).epsilon(1e-5));
  CHECK(lo.velocity == Approx(hi.velocity).epsilon(1e-5));
  CHECK(lo.mass_flow == Approx(hi.mass_flow).epsilon(1e-5));
  CHECK(lo.momentum_flux == Approx(hi.momentum_flux).epsilon(1e-5));
  CHECK(lo.equivalent_velocity == Approx(hi.equivalent_velocity).epsilon(1e-5));
  CHECK(lo.equivalent_diameter == Approx(hi.equivalent_diameter).epsilon(1e-5));
  CHECK_THROWS_AS(at(-1.0), std::invalid_argument);
}

namespace {

std::filesystem::path write_case(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "sortflow_jet_keys";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

Case load(const std::string& name, const std::string& text) {
  CaseSchema s;
  declare_fluid_keys(s);
  declare_jet_keys(s);
  Case c = Case::parse(write_case(name, text), {});
  c.validate(s);
  return c;
}

/// A case with an inflow group "exit" (with `exit_keys` added) and a wall "plate".
std::string base_with(const std::string& exit_keys) {
  return "[mesh]\nfile = \"nozzle_jet.geo\"\n[boundary.plate]\nkind = \"wall\"\n"
         "[boundary.exit]\nkind = \"inflow\"\n" +
         exit_keys;
}
const std::string base = base_with("");

/// The messages of the InputError `f` throws (empty if none).
template <class F>
std::vector<std::string> errors_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.messages();
  }
  return {};
}

}  // namespace

TEST_CASE("[jet]: the equivalent exit goes to the mesh and the inflow", "[unit][jet]") {
  const Case c = load("jet.toml", base +
                                      "[jet]\nnozzle = \"isentropic\"\nsupply_pressure = 1.0e5\n"
                                      "exit_diameter = 2.0e-3\n");
  const auto jet = jet_from_case(c);
  REQUIRE(jet);
  CHECK(jet->exit.equivalent_velocity == Approx(323.89).epsilon(2e-4));
  MeshSource src = mesh_source_from_case(c, false);
  apply_jet(*jet, src);
  CHECK(src.parameters.at("d") == Approx(2.20764e-3).epsilon(1e-4));
  FluidProblem pb = fluid_problem_from_case(c, 2);
  apply_jet(*jet, pb);
  CHECK(pb.boundaries[1].normal_velocity(0, 0, 0, 0) == Approx(323.89).epsilon(2e-4));
  CHECK(pb.properties.density == Approx(1.20433).epsilon(1e-5));
  CHECK(pb.properties.viscosity == Approx(1.81332e-5).epsilon(1e-5));
  CHECK(describe(jet->exit).find("U_eq = 323.89 m/s, d_eq = 2.2076 mm") != std::string::npos);
  // without jet.nozzle: no jet, and the fluid keys are untouched
  const Case none = load("nojet.toml", base);
  CHECK_FALSE(jet_from_case(none));
}

TEST_CASE("[jet]: bad input names the key, value and line", "[unit][jet]") {
  // supply pressure in bar by mistake: below the 100 Pa floor; missing exit diameter
  auto m = errors_of(
      [] { load("bar.toml", base + "[jet]\nnozzle = \"isentropic\"\nsupply_pressure = 1.0\n"); });
  REQUIRE(m.size() == 2);
  CHECK(m[0].find("jet.supply_pressure") != std::string::npos);
  CHECK(m[0].find("bar.toml:9") != std::string::npos);
  CHECK(m[1].find("missing required key jet.exit_diameter") != std::string::npos);
  // the exit group is a wall, the mesh parameter and the density are given twice
  const Case c = load("clash.toml", base +
                                        "[mesh.parameters]\nd = 2e-3\n"
                                        "[fluid]\ndensity = 1000.0\n"
                                        "[jet]\nnozzle = \"isentropic\"\nsupply_pressure = 1e5\n"
                                        "exit_diameter = 2e-3\nexit_group = \"plate\"\n");
  m = errors_of([&] { jet_from_case(c); });
  REQUIRE(m.size() == 3);
  CHECK(m[0].find("jet.exit_group") != std::string::npos);
  CHECK(m[0].find("clash.toml:15") != std::string::npos);
  CHECK(m[1].find("mesh.parameters.d") != std::string::npos);
  CHECK(m[2].find("fluid.density") != std::string::npos);
  CHECK(m[2].find("1.2043") != std::string::npos);
  // the inflow's own velocity clashes with U_eq
  const Case v = load("vel.toml", base_with("normal_velocity = 3.0\n") +
                                      "[jet]\nnozzle = \"isentropic\"\nsupply_pressure = 1e5\n"
                                      "exit_diameter = 2e-3\n");
  m = errors_of([&] { jet_from_case(v); });
  REQUIRE(m.size() == 1);
  CHECK(m[0].find("boundary.exit.normal_velocity") != std::string::npos);
  CHECK(m[0].find("vel.toml:7") != std::string::npos);
}

TEST_CASE("[jet]: the rounded exit keeps the momentum flux", "[unit][jet]") {
  // Hand values (R = 1, δ = 0.1 R, f = s(2 − s) on the ramp): ⟨1 − f⟩ = 2δ(R/3 − δ/12) = 0.065,
  // ⟨1 − f²⟩ = 2δ((R − δ)·7/15 + δ/3) = 0.0906667, so ⟨f⟩ = 0.935, ⟨f²⟩ = 0.9093333 and
  // U_c/U_eq = 1/√⟨f²⟩ = 1.0486690, volume flux ⟨f⟩/√⟨f²⟩ = 0.9805055. The code's midpoint
  // rule on 20,000 rings is within 1e-8 of these: tolerance 1e-7 relative.
  const RoundedExit re = rounded_exit(2e-3, 0.05, 100.0);
  CHECK(re.radius == Approx(1e-3).epsilon(1e-12));
  CHECK(re.edge == Approx(1e-4).epsilon(1e-12));
  CHECK(re.centre_velocity == Approx(100.0 / std::sqrt(1.0 - 0.2 * (0.9 * 7.0 / 15.0 + 0.1 / 3.0))).epsilon(1e-7));
  CHECK(re.centre_velocity == Approx(104.86690).epsilon(1e-7));
  CHECK(re.volume_flux_ratio == Approx(0.935 / std::sqrt(0.9093333333)).epsilon(1e-7));
  // the case keys: the profile on the exit, r = y in the axisymmetric half-plane
  const Case c = load("round.toml", base +
                                        "[fluid]\ngeometry = \"axisymmetric\"\ngravity = [0.0, 0.0]\n"
                                        "[jet]\nnozzle = \"isentropic\"\nsupply_pressure = 1.0e5\n"
                                        "exit_diameter = 2.0e-3\nexit_profile = \"rounded\"\n");
  const auto jet = jet_from_case(c);
  REQUIRE(jet);
  CHECK(jet->rounded);
  CHECK(jet->edge_width == 0.05);
  FluidProblem pb = fluid_problem_from_case(c, 2);
  apply_jet(*jet, pb);
  const double d = jet->exit.equivalent_diameter, U = jet->exit.equivalent_velocity, Uc = 1.0486690 * U;
  const Expression& u = pb.boundaries[1].normal_velocity;
  CHECK(u(0, 0, 0, 0) == Approx(Uc).epsilon(1e-7));
  CHECK(u(0, 0.45 * d, 0, 0) == Approx(Uc).epsilon(1e-7));        // the edge starts at R − δ
  CHECK(u(0, 0.475 * d, 0, 0) == Approx(0.75 * Uc).epsilon(1e-7));  // s = 1/2: f = 3/4
  CHECK(std::abs(u(0, 0.5 * d, 0, 0)) < 1e-9 * U);                  // 0 at the lip
  CHECK(describe_exit_profile(*jet).find("volume flux 0.9805 U_eq A_eq") != std::string::npos);
  // the default is the top hat
  const Case t = load("tophat.toml", base + "[jet]\nnozzle = \"isentropic\"\nsupply_pressure = 1.0e5\n"
                                            "exit_diameter = 2.0e-3\n");
  CHECK_FALSE(jet_from_case(t)->rounded);
  CHECK(describe_exit_profile(*jet_from_case(t)).empty());
}
