// The Nitsche wall term's two forms (docs/MODEL.md §1.1, issue 22): the coefficients each form
// gives, the case keys that choose it, and closed-form checks on the assembled Jacobian that the
// paper form holds the normal part with 2C and the tangential part with C, and that the length
// in C μ/h_n is the height of the facet's cell normal to the facet (h_n = d|K|/|F|), not the
// facet's own length nor the cell's equivalent diameter.
//
// The penalty ∫ (μ/h_n)[C_t (I − n⊗n) + C_n n⊗n](u − u_Γ)·w is the only term of the residual
// that depends on C, and it is linear in (C_t, C_n), so the difference of two Jacobians that
// differ only in the coefficients of one wall is that term alone:
//   ΔJ[(a,i),(b,j)] = (μ/h_n)[ΔC_t (δ_ij − n_i n_j) + ΔC_n n_i n_j] ∫_Γ N_a N_b,
// with ∫_F N_a N_b = |F|(1 + δ_ab)/(d(d+1)) on a facet F (exact for P1), and, applied to the
// uniform field e_j, Σ_a ΔJ[(a,j), ·]·e_j = (μ/h_n) ΔC_j |Γ|. On the structured box meshes used
// here every cell with a facet on the bottom (y = 0) has its other node(s) on y = h_y, so h_n = h_y.
// Tolerances: the hand values are exact up to round-off of sums of O(10) terms of size
// O(μC/h_n |F|): a relative 1e-10 (the residual is assembled in double precision; 1e-10 leaves
// six orders above the ~1e-16 round-off and is far below any wrong length, which would be off
// by a factor ≥ 1.7).
#include "tests/verification/fluid_fem/fluid_test_util.h"  // first: Catch's listener interface

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/input_error.h"
#include "fluid_fem/fluid_keys.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Vec3;

namespace {

constexpr double kMu = 0.01, kC = 600.0;

/// The Jacobian column of dof (node, comp) applied to `v` for a box whose bottom is a wall of
/// coefficients set by `bottom`, top a pressure outlet, the other sides slip (their terms are
/// the same in every problem compared and cancel in the differences).
std::vector<double> jacobian_times(const sortflow::Mesh& mesh, const BoundaryCondition& bottom,
                                   const std::vector<double>& v) {
  FluidProblem pb;
  pb.properties.density = 1.0;
  pb.properties.viscosity = kMu;
  pb.boundaries.push_back(bottom);
  pb.boundaries.push_back(pressure("top", "0"));
  for (const auto& g : box_groups(mesh.dim()))
    if (g != "bottom" && g != "top") pb.boundaries.push_back(slip(g, 10.0));
  FluidSolver s(mesh, pb);
  std::vector<double> x(mesh.n_nodes() * (mesh.dim() + 1), 0.0);
  s.set_raw_state(x);
  (void)s.residual(0.0);  // assembles the Jacobian at u = 0, p = 0 (steady)
  return s.jacobian_times(v);
}

BoundaryCondition bottom_wall(double C, WallPenaltyForm form) {
  BoundaryCondition b = wall("bottom", C);
  b.penalty_form = form;
  return b;
}

/// Σ over the bottom nodes of ΔJ·e_j in component j (other rows of the difference must be 0).
struct Sums {
  double on_bottom = 0.0, elsewhere = 0.0;
};
Sums difference_sums(const sortflow::Mesh& mesh, const BoundaryCondition& a,
                     const BoundaryCondition& b, int comp) {
  const int bs = mesh.dim() + 1;
  std::vector<double> v(mesh.n_nodes() * bs, 0.0);
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) v[i * bs + comp] = 1.0;
  const std::vector<double> ja = jacobian_times(mesh, a, v), jb = jacobian_times(mesh, b, v);
  Sums s;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i)
    for (int k = 0; k < bs; ++k) {
      const double d = ja[i * bs + k] - jb[i * bs + k];
      if (k == comp && mesh.node(static_cast<Index>(i))[1] < 1e-12)
        s.on_bottom += d;
      else
        s.elsewhere += std::abs(d);
    }
  return s;
}

std::filesystem::path write_case(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "sortflow_nitsche_keys";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

FluidProblem problem_of(const std::string& wall_keys) {
  sortflow::CaseSchema s;
  declare_fluid_keys(s);
  const std::string text = "[mesh]\nfile = \"box.geo\"\n[boundary.walls]\nkind = \"wall\"\n" +
                           wall_keys + "[boundary.grid]\nkind = \"inflow\"\npenalty = 100.0\n";
  sortflow::Case c = sortflow::Case::parse(write_case("nitsche.toml", text), {});
  c.validate(s);
  return fluid_problem_from_case(c, 3);
}

const BoundaryCondition& group(const FluidProblem& pb, const std::string& name) {
  for (const auto& b : pb.boundaries)
    if (b.group == name) return b;
  FAIL("no group " << name);
  return pb.boundaries.front();
}

}  // namespace

TEST_CASE("Nitsche coefficients of the two wall forms", "[unit][nitsche]") {
  BoundaryCondition w = wall("w", 600.0);
  NitscheCoefficients c = nitsche_coefficients(w);  // the default: the paper's form
  CHECK(c.tangential == 600.0);
  CHECK(c.normal == 1200.0);
  w.penalty_form = WallPenaltyForm::isotropic;
  c = nitsche_coefficients(w);
  CHECK(c.tangential == 600.0);
  CHECK(c.normal == 600.0);
  w.normal_penalty = 50.0;  // given: it wins over either form
  CHECK(nitsche_coefficients(w).normal == 50.0);
  w.penalty_form = WallPenaltyForm::paper;
  CHECK(nitsche_coefficients(w).normal == 50.0);
  // slip and inflow are not walls: C_n = C whatever penalty_form holds
  for (BoundaryCondition b : {slip("s", 20.0), inflow("i", "1", 20.0)}) {
    b.penalty_form = WallPenaltyForm::paper;
    CHECK(nitsche_coefficients(b).tangential == 20.0);
    CHECK(nitsche_coefficients(b).normal == 20.0);
  }
}

TEST_CASE("boundary.<g>.penalty_form: default paper, isotropic on request", "[unit][nitsche]") {
  {
    const FluidProblem pb = problem_of("penalty = 600.0\n");
    CHECK(group(pb, "walls").penalty_form == WallPenaltyForm::paper);
    CHECK(nitsche_coefficients(group(pb, "walls")).normal == 1200.0);
    // the bottom grid (an inflow) keeps C_n = C
    CHECK(nitsche_coefficients(group(pb, "grid")).normal == 100.0);
  }
  {
    const FluidProblem pb = problem_of("penalty = 600.0\npenalty_form = \"isotropic\"\n");
    CHECK(nitsche_coefficients(group(pb, "walls")).normal == 600.0);
  }
  {
    const FluidProblem pb = problem_of("penalty = 600.0\nnormal_penalty = 900.0\n");
    CHECK(nitsche_coefficients(group(pb, "walls")).normal == 900.0);
  }
  // both at once: refused, naming the key
  std::vector<std::string> msgs;
  try {
    problem_of("penalty = 600.0\nnormal_penalty = 900.0\npenalty_form = \"paper\"\n");
  } catch (const sortflow::InputError& e) {
    msgs = e.messages();
  }
  REQUIRE(msgs.size() == 1);
  CHECK_THAT(msgs[0], Catch::Contains("boundary.walls.penalty_form") &&
                          Catch::Contains("normal_penalty"));
  // and by the check every runner makes before it computes (sortflow check, run)
  {
    sortflow::CaseSchema schema;
    declare_fluid_keys(schema);
    std::string text = "[mesh]\nfile = \"box.geo\"\n";
    for (const char* g : {"left", "right", "top"})
      text += std::string("[boundary.") + g + "]\nkind = \"slip\"\n";
    text += "[boundary.bottom]\nkind = \"wall\"\nnormal_penalty = 9.0\npenalty_form = \"isotropic\"\n";
    sortflow::Case c = sortflow::Case::parse(write_case("nitsche_check.toml", text), {});
    c.validate(schema);
    const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {2, 2, 1}, Vec3(1, 1, 0));
    std::vector<std::string> m;
    try {
      check_fluid_boundaries(c, mesh);
    } catch (const sortflow::InputError& e) {
      m = e.messages();
    }
    REQUIRE(m.size() == 1);
    CHECK_THAT(m[0], Catch::Contains("boundary.bottom.penalty_form"));
  }
  // an unknown form: refused by the schema
  CHECK_THROWS_AS(problem_of("penalty_form = \"strong\"\n"), sortflow::InputError);
}

TEST_CASE("paper form: normal part 2C, tangential C; h_n the cell height (2D hand values)",
          "[unit][nitsche]") {
  // 4 x 4 cells of h_x = 0.5, h_y = 0.1: h_n = h_y = 0.1 on the bottom, while the facet's length
  // is 0.5 and the cell's equivalent diameter (4|K|/π)^½ = 0.178.
  const double hx = 0.5, hy = 0.1;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {4, 4, 1}, Vec3(4 * hx, 4 * hy, 0));
  const double k = kMu * kC / hy;  // μC/h_n = 60
  const auto paper = bottom_wall(kC, WallPenaltyForm::paper);
  const auto iso = bottom_wall(kC, WallPenaltyForm::isotropic);
  const auto iso2 = bottom_wall(2 * kC, WallPenaltyForm::isotropic);

  // one column: the bottom node at x = 1 (two bottom facets), its neighbour at x = 1.5
  Index a = -1, b = -1;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    if (std::abs(x[1]) < 1e-12 && std::abs(x[0] - 1.0) < 1e-12) a = static_cast<Index>(i);
    if (std::abs(x[1]) < 1e-12 && std::abs(x[0] - 1.5) < 1e-12) b = static_cast<Index>(i);
  }
  REQUIRE(a >= 0);
  REQUIRE(b >= 0);
  const int bs = 3;
  auto column = [&](const BoundaryCondition& w, int comp) {
    std::vector<double> v(mesh.n_nodes() * bs, 0.0);
    v[static_cast<std::size_t>(a) * bs + comp] = 1.0;
    return jacobian_times(mesh, w, v);
  };
  auto at = [&](const std::vector<double>& j, Index node, int comp) {
    return j[static_cast<std::size_t>(node) * bs + comp];
  };
  // ∫N_aN_a over the two facets of a: 2 h_x · 2/6; ∫N_aN_b over their common facet: h_x/6
  const double maa = 2 * hx / 3, mab = hx / 6;
  const double tol = 1e-10 * k * maa;
  double measured = 0.0;
  {
    // normal (y) column: paper − isotropic = the extra C on the normal part
    const auto jp = column(paper, 1), ji = column(iso, 1);
    measured = at(jp, a, 1) - at(ji, a, 1);
    CHECK(std::abs(at(jp, a, 1) - at(ji, a, 1) - k * maa) < tol);  // 20
    CHECK(std::abs(at(jp, b, 1) - at(ji, b, 1) - k * mab) < tol);  // 5
    CHECK(std::abs(at(jp, a, 0) - at(ji, a, 0)) < tol);            // no normal-tangential mix
    double other = 0.0;
    for (std::size_t i = 0; i < jp.size(); ++i) other += std::abs(jp[i] - ji[i]);
    CHECK(std::abs(other - k * (maa + mab + mab)) < 3 * tol);  // rows a, b and the left one only
  }
  {
    // tangential (x) column: paper and isotropic hold it with the same C
    const auto jp = column(paper, 0), ji = column(iso, 0);
    double diff = 0.0;
    for (std::size_t i = 0; i < jp.size(); ++i) diff += std::abs(jp[i] - ji[i]);
    CHECK(diff < tol);
    // and that C enters as μC/h_n with h_n = h_y: isotropic 2C − isotropic C
    const auto j2 = column(iso2, 0);
    CHECK(std::abs(at(j2, a, 0) - at(ji, a, 0) - k * maa) < tol);
    CHECK(std::abs(at(j2, b, 0) - at(ji, b, 0) - k * mab) < tol);
  }
  if (rank() == 0)
    std::printf(
        "Nitsche 2D: mu C/h_n = %.1f with h_n = %.2f (facet length %.2f); normal entry paper - "
        "isotropic %.6f (hand mu C/h_n 2h_x/3 = %.6f)\n",
        k, hy, hx, measured, k * maa);
}

TEST_CASE("paper form: normal part 2C, tangential C over a whole wall (3D)", "[unit][nitsche]") {
  // 3 x 3 x 3 cells of 0.2 x 0.1 x 0.3 m (Kuhn tetrahedra): h_n = h_y = 0.1 on the bottom.
  const double hy = 0.1, area = 0.6 * 0.9;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(3, {3, 3, 3}, Vec3(0.6, 3 * hy, 0.9));
  const double k = kMu * kC / hy;
  const auto paper = bottom_wall(kC, WallPenaltyForm::paper);
  const auto iso = bottom_wall(kC, WallPenaltyForm::isotropic);
  const auto iso2 = bottom_wall(2 * kC, WallPenaltyForm::isotropic);
  const double tol = 1e-10 * k * area;
  // normal: Σ_a (ΔJ e_y)_(a,y) = (μ C/h_n)|Γ| for paper − isotropic, nothing else changes
  const Sums n = difference_sums(mesh, paper, iso, 1);
  CHECK(std::abs(n.on_bottom - k * area) < tol);
  CHECK(n.elsewhere < tol);
  // tangential (x and z): no difference between the forms
  for (int comp : {0, 2}) {
    const Sums t = difference_sums(mesh, paper, iso, comp);
    CHECK(std::abs(t.on_bottom) < tol);
    CHECK(t.elsewhere < tol);
    // the scale μC/h_n·|Γ|, h_n = h_y: isotropic 2C − isotropic C
    const Sums t2 = difference_sums(mesh, iso2, iso, comp);
    CHECK(std::abs(t2.on_bottom - k * area) < tol);
  }
}
