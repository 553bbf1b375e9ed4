// The mass-flow feed: over 10 s at 20 g/s the fed mass is the set rate to within one grain
// (the spec asks 2 %), the mix holds its mass fractions to one grain, no grain is placed
// overlapping another, the diameters stay in their range; a restored state continues the feed
// exactly.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <vector>

#include "cases/belt_sorter/mass_flow_feed.h"
#include "core/checkpoint.h"

using namespace sortflow;
using namespace sortflow::belt_sorter;

namespace {

FeedClass sphere_class(const std::string& name, int material, double rho, double fraction,
                       bool normal = false) {
  FeedClass k;
  k.name = name;
  k.material = material;
  k.density = rho;
  k.fraction = fraction;
  k.normal = normal;
  k.d_min = 0.004;
  k.d_max = 0.008;
  k.d_mean = 0.006;
  k.d_std = 0.001;
  return k;
}

/// The grains inserted since `from` overlap no other grain (bounding spheres).
bool placed_without_overlap(const nscd::Grains& g, Index from) {
  for (Index i = from; i < g.size(); ++i)
    for (Index j = 0; j < g.size(); ++j)
      if (j != i && (g.x[i] - g.x[j]).norm() < g.radius[i] + g.radius[j]) return false;
  return true;
}

}  // namespace

TEST_CASE("mass-flow feed: 20 g/s over 10 s, two classes 50:50", "[belt_sorter]") {
  nscd::GrainSystem sys(3);
  sys.laws().add_material({"sand_lime_brick", 2565.0});
  sys.laws().add_material({"brick", 2541.0});
  FeedInlet in;
  in.lo = Vec3(0, -0.06, 0.1);
  in.hi = Vec3(0.05, 0.06, 0.14);
  in.rate = 0.02;
  MassFlowFeed feed({sphere_class("slb", 0, 2565, 0.5), sphere_class("brick", 1, 2541, 0.5, true)},
                    in, 7, sys);
  // The largest grain: 8 mm at 2565 kg/m^3.
  const double m_max = 2565.0 * std::acos(-1.0) / 6 * std::pow(0.008, 3);
  const double dt = 1e-3;
  bool overlaps = false, owed_ok = true;
  for (int step = 0; step <= 10000; ++step) {
    const double t = step * dt;
    const Index before = sys.grains().size();
    feed.feed(sys, t);
    overlaps = overlaps || !placed_without_overlap(sys.grains(), before);
    const double owed = in.rate * t - feed.fed_mass();
    owed_ok = owed_ok && owed >= -1e-15 && owed < m_max;
    // The grains leave the inlet downwards at 1 m/s (a stream onto the slide); gone below it.
    nscd::Grains& g = sys.grains();
    for (Index i = 0; i < g.size(); ++i) g.x[i].z() -= 1.0 * dt;
    g.remove_if([&](Index i) { return g.x[i].z() + g.radius[i] < in.lo.z(); });
  }
  CHECK_FALSE(overlaps);
  CHECK(owed_ok);  // 0 <= R t - M_fed < one grain after every call
  // 2 % is the spec; the generation's bound is one grain (0.69 g of 200 g, 0.34 %).
  const double set = in.rate * 10.0;
  CHECK(std::abs(feed.fed_mass() / set - 1) < 0.02);
  CHECK(std::abs(feed.fed_mass() - set) < m_max);
  // The class furthest behind its share comes next: each class within one grain of its share.
  for (double m : feed.class_mass()) CHECK(std::abs(m - 0.5 * feed.fed_mass()) < m_max);
  CHECK(feed.fed_count() > 500);
  for (Index id = 0; id < feed.fed_count(); ++id) CHECK(feed.class_of(id) >= 0);
}

TEST_CASE("mass-flow feed: diameters in range, normal distribution around its mean",
          "[belt_sorter]") {
  nscd::GrainSystem sys(3);
  sys.laws().add_material({"a", 1000.0});
  FeedInlet in;
  in.lo = Vec3(0, 0, 0);
  in.hi = Vec3(1, 1, 1);
  in.rate = 1.0;
  MassFlowFeed feed({sphere_class("a", 0, 1000, 1.0, true)}, in, 3, sys);
  feed.feed(sys, 0.2);  // 200 g of ~0.11 g grains: ~1800 grains in a 1 m box
  const nscd::Grains& g = sys.grains();
  REQUIRE(g.size() > 1000);
  double mean = 0;
  for (Index i = 0; i < g.size(); ++i) {
    CHECK(2 * g.radius[i] >= 0.004);
    CHECK(2 * g.radius[i] <= 0.008);
    mean += 2 * g.radius[i] / g.size();
  }
  // Truncation at +-2 sigma is symmetric about 6 mm: the sample mean's standard error is
  // ~0.9 sigma / sqrt(n) < 3e-5 m; 1e-4 m is > 3 standard errors.
  CHECK(std::abs(mean - 0.006) < 1e-4);
}

TEST_CASE("mass-flow feed: a restored state continues the feed exactly", "[belt_sorter]") {
  // Feed A runs 0.5 s, saves its state and its grains; feed B (another seed, so nothing it holds
  // of its own survives) restores both and continues beside A for 0.5 s more. Same operations
  // from the same state: every grain and counter must be equal bit for bit (no tolerance).
  FeedInlet in;
  in.lo = Vec3(0, -0.06, 0.1);
  in.hi = Vec3(0.05, 0.06, 0.14);
  in.rate = 0.02;
  const auto classes = [] {
    return std::vector<FeedClass>{sphere_class("slb", 0, 2565, 0.3),
                                  sphere_class("brick", 1, 2541, 0.7, true)};
  };
  nscd::GrainSystem sa(3), sb(3);
  for (auto* s : {&sa, &sb}) {
    s->laws().add_material({"sand_lime_brick", 2565.0});
    s->laws().add_material({"brick", 2541.0});
  }
  MassFlowFeed a(classes(), in, 7, sa), b(classes(), in, 8, sb);
  const double dt = 1e-3;
  const auto step = [&](MassFlowFeed& f, nscd::GrainSystem& s, int k) {
    f.feed(s, k * dt);
    nscd::Grains& g = s.grains();
    for (Index i = 0; i < g.size(); ++i) g.x[i].z() -= 1.0 * dt;  // out of the inlet at 1 m/s
    g.remove_if([&](Index i) { return g.x[i].z() + g.radius[i] < in.lo.z(); });
  };
  for (int k = 0; k <= 500; ++k) step(a, sa, k);
  const auto file = std::filesystem::temp_directory_path() / "sortflow_test_feed_state.ckpt";
  {
    CheckpointWriter w;
    a.save_state(w, "feed/");
    sa.save_state(w, "sys/");
    w.write(file);
  }
  const CheckpointReader r(file);
  b.restore_state(r, "feed/");
  sb.restore_state(r, "sys/");
  std::filesystem::remove(file);
  for (int k = 501; k <= 1000; ++k) {
    step(a, sa, k);
    step(b, sb, k);
  }
  // 20 g in 1 s of grains of ~0.3 g (6 mm at 2550 kg/m^3): ~65 grains, about half after the
  // restore; the guard asks enough of them for the comparison to mean something.
  REQUIRE(a.fed_count() > 40);
  CHECK(b.fed_count() == a.fed_count());
  CHECK(b.fed_mass() == a.fed_mass());
  CHECK(b.class_mass() == a.class_mass());
  const nscd::Grains &ga = sa.grains(), &gb = sb.grains();
  REQUIRE(gb.size() == ga.size());
  bool same = true;
  for (Index i = 0; i < ga.size(); ++i)
    same = same && ga.x[i] == gb.x[i] && ga.radius[i] == gb.radius[i] && ga.id[i] == gb.id[i] &&
           b.class_of(gb.id[i]) == a.class_of(ga.id[i]);
  CHECK(same);
}
