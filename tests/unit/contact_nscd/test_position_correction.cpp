// Unit tests of the split position correction (contact_nscd/position_correction.h) on small
// hand-built problems with closed-form answers: a pair pushed back to the slop with the
// displacements split by the inverse masses (the centre of mass stays), a grain on a floor, a
// column whose other contacts absorb the correction within their allowance (so it does not
// propagate), and a problem without overlap beyond the limit (nothing moves).
#include <omp.h>
#include <catch2/catch.hpp>

#include <vector>

#include "contact_nscd/position_correction.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

/// Rows along y between the listed body pairs (b = -1: a floor below a), with the CSR
/// adjacency and W_nn from the inverse masses.
struct Chain {
  std::vector<ContactRow> rows;
  std::vector<double> inv_mass, gap;
  std::vector<Index> off, adj;
  Chain(std::vector<double> im, std::vector<std::pair<Index, Index>> pairs, std::vector<double> g)
      : inv_mass(std::move(im)), gap(std::move(g)) {
    for (auto [a, b] : pairs) {
      ContactRow c;
      c.a = a;
      c.b = b;
      c.n = Vec3::UnitY();  // from b (below) to a (above)
      c.inv_w_nn = 1.0 / (inv_mass[a] + (b >= 0 ? inv_mass[b] : 0.0));
      rows.push_back(c);
    }
    build_body_rows(rows, static_cast<Index>(inv_mass.size()), off, adj);
  }
  /// The problem on `g` (in: predicted gaps; out: corrected).
  PositionProblem problem(std::vector<double>& g, double slop, double limit, double tol) const {
    PositionProblem p;
    p.rows = rows;
    p.gap = g;
    p.inv_mass = inv_mass;
    p.body_offsets = off;
    p.body_rows = adj;
    p.slop = slop;
    p.limit = limit;
    p.tol = tol;
    p.requeue = 1.0;
    return p;
  }
};

constexpr double kSlop = 2e-6, kLimit = 9e-6, kTol = 1e-8;

}  // namespace

TEST_CASE("position correction: a pair beyond the limit is pushed back to the slop",
          "[unit][nscd]") {
  // body 0 (m = 2) above body 1 (m = 1), overlap 1.5e-5 > limit
  Chain ch({0.5, 1.0}, {{0, 1}}, {-1.5e-5});
  std::vector<double> gap = ch.gap;
  PositionCorrector pc;
  const PositionResult res = pc.solve(ch.problem(gap, kSlop, kLimit, kTol));
  CHECK(res.status == SolveStatus::converged);
  CHECK(res.n_seeds == 1);
  const double d = 1.5e-5 - kSlop;  // separation the correction makes
  CHECK(gap[0] == Approx(-kSlop).margin(kTol));
  // displacements along n in the ratio of the inverse masses; the centre of mass stays
  CHECK(pc.displacement(0).y() == Approx(d / 3.0).epsilon(1e-12));
  CHECK(pc.displacement(1).y() == Approx(-2.0 * d / 3.0).epsilon(1e-12));
  CHECK(std::abs(2.0 * pc.displacement(0).y() + pc.displacement(1).y()) < 1e-20);
  CHECK(pc.displacement(0).x() == 0.0);
  CHECK(pc.moved().size() == 2);
}

TEST_CASE("position correction: a grain in the floor moves up by overlap - slop", "[unit][nscd]") {
  Chain ch({1.0}, {{0, -1}}, {-3e-5});
  std::vector<double> gap = ch.gap;
  PositionCorrector pc;
  pc.solve(ch.problem(gap, kSlop, kLimit, kTol));
  CHECK(pc.displacement(0).y() == Approx(3e-5 - kSlop).epsilon(1e-12));
  CHECK(gap[0] == Approx(-kSlop).margin(kTol));
}

TEST_CASE("position correction: neighbours absorb the correction within the limit",
          "[unit][nscd]") {
  // floor - 0 - 1 - 2 (equal masses): 0-1 overlaps by 1.2e-5 > limit, the floor contact
  // touches (gap 0) and 1-2 overlaps by 3e-6. The separation of 1e-5 is shared by 0 (down
  // 5e-6) and 1 (up 5e-6); 0 may sink into the floor and 1 into 2 up to the limit (9e-6), so
  // 2 does not move.
  Chain ch({1.0, 1.0, 1.0}, {{0, -1}, {1, 0}, {2, 1}}, {0.0, -1.2e-5, -3e-6});
  std::vector<double> gap = ch.gap;
  PositionCorrector pc;
  const PositionResult res = pc.solve(ch.problem(gap, kSlop, kLimit, kTol));
  CHECK(res.status == SolveStatus::converged);
  CHECK(gap[1] == Approx(-kSlop).margin(kTol));  // the seed, at the slop
  CHECK(gap[0] == Approx(-5e-6).margin(kTol));   // sunk within the limit
  CHECK(gap[2] == Approx(-8e-6).margin(kTol));   // deepened within the limit
  CHECK(pc.displacement(2).norm() == 0.0);       // not propagated
  CHECK(pc.displacement(0).y() == Approx(-5e-6).margin(kTol));
  CHECK(pc.displacement(1).y() == Approx(5e-6).margin(kTol));
}

TEST_CASE("position correction: nothing beyond the limit, nothing moves", "[unit][nscd]") {
  Chain ch({1.0, 1.0}, {{0, -1}, {1, 0}}, {-8e-6, 1e-3});
  std::vector<double> gap = ch.gap;
  PositionCorrector pc;
  const PositionResult res = pc.solve(ch.problem(gap, kSlop, kLimit, kTol));
  CHECK(res.pops == 0);
  CHECK(pc.moved().empty());
  CHECK(gap == ch.gap);
  // a second solve forgets the first one's displacements
  Chain ch2({1.0}, {{0, -1}}, {-2e-5});
  std::vector<double> gap2 = ch2.gap;
  pc.solve(ch2.problem(gap2, kSlop, kLimit, kTol));
  REQUIRE(pc.moved().size() == 1);
  pc.solve(ch2.problem(gap2, kSlop, 1.0, kTol));  // limit 1 m: nothing to correct
  CHECK(pc.moved().empty());
  CHECK(pc.displacement(0).norm() == 0.0);
}

TEST_CASE("position correction by regions: the serial corrector's answer", "[unit][nscd]") {
  // floor - 0 - 1 - ... - 11 (equal masses), bodies 0-5 in region 0 and 6-11 in region 1,
  // the row 6-5 joining them. Overlaps beyond the limit in each region and on the interface
  // row; the displacements are the unique minimiser of the mass-weighted norm, so both
  // visiting orders give them to the accuracy.
  std::vector<std::pair<Index, Index>> pairs = {{0, -1}};
  for (Index i = 1; i < 12; ++i) pairs.push_back({i, i - 1});
  std::vector<double> g0(12, -4e-6);
  g0[2] = -2.0e-5;  // region 0
  g0[6] = -1.5e-5;  // the interface row 6-5
  g0[9] = -3.0e-5;  // region 1
  Chain ch(std::vector<double>(12, 1.0), pairs, g0);
  std::vector<int> region(12);
  for (Index r = 0; r < 12; ++r) {
    const ContactRow& c = ch.rows[r];
    const int ra = c.a < 6 ? 0 : 1;
    region[r] = c.b < 0 || (c.b < 6 ? 0 : 1) == ra ? ra : -1;
  }
  REQUIRE(region[6] == -1);
  omp_set_num_threads(2);
  std::vector<double> gs = ch.gap, gr = ch.gap;
  PositionCorrector serial, by_regions;
  // a chain of 12 at an accuracy of 1e-8 m: a few thousand pops (Gauss–Seidel on a chain)
  PositionProblem ps = ch.problem(gs, kSlop, kLimit, kTol);
  ps.max_pops_per_contact = 1e4;
  const PositionResult rs = serial.solve(ps);
  PositionProblem pr = ch.problem(gr, kSlop, kLimit, kTol);
  pr.max_pops_per_contact = 1e4;
  pr.region_of_row = region;
  pr.n_regions = 2;
  const PositionResult rr = by_regions.solve(pr);
  INFO("pops serial " << rs.pops << " regions " << rr.pops);
  CHECK(rs.status == SolveStatus::converged);
  CHECK(rr.status == SolveStatus::converged);
  CHECK(rr.n_seeds == 3);
  for (Index r = 0; r < 12; ++r) {
    INFO("row " << r);
    CHECK(gr[r] == Approx(gs[r]).margin(4 * kTol));
    CHECK(gr[r] >= -kLimit - kTol);  // no row beyond the limit
  }
  CHECK(gr[2] == Approx(-kSlop).margin(kTol));  // the seeds at the slop
  CHECK(gr[9] == Approx(-kSlop).margin(kTol));
  for (Index i = 0; i < 12; ++i)
    CHECK((by_regions.displacement(i) - serial.displacement(i)).norm() <= 4 * kTol);
  CHECK(by_regions.moved().size() == serial.moved().size());
}
