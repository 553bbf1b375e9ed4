// One-way field: a field written by XdmfFieldWriter is loaded (last step or a given one) and
// sampled exactly (a linear field is reproduced to round-off by P1 interpolation); copies
// translated along a bar take the larger-magnitude velocity where they overlap; each copy is
// switched by its schedule [t_on, t_off); bad files and datasets are InputErrors.
#include <catch2/catch.hpp>

#include <filesystem>
#include <random>
#include <unistd.h>

#include "core/input_error.h"
#include "core/output.h"
#include "coupling/one_way_field.h"

using namespace sortflow;
using namespace sortflow::coupling;

namespace {

// |u| decreases then increases in x, so a copy shifted by 0.5 wins in part of the overlap.
Vec3 linear(const Vec3& x) { return Vec3(1.0 - 1.5 * x.x(), 0.5 + 3.0 * x.y() - 0.2 * x.x(), 0.0); }

std::filesystem::path write_field(const std::string& tag) {
  const auto dir = std::filesystem::temp_directory_path() / ("sortflow_oneway_" + tag + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  Mesh m = make_box_mesh(2, {4, 5, 0}, Vec3(1.0, 1.0, 0.0));
  std::vector<double> zero(3 * m.n_nodes(), 0.0), u(3 * m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    const Vec3 v = linear(m.node(static_cast<Index>(i)));
    for (int k = 0; k < 3; ++k) u[3 * i + k] = v[k];
  }
  std::vector<double> p(m.n_nodes(), 1.0);
  XdmfFieldWriter w(dir, "jet", m);
  w.write(0.0, {{"velocity", 3, zero.data()}, {"pressure", 1, p.data()}});
  w.write(1.0, {{"velocity", 3, u.data()}, {"pressure", 1, p.data()}});
  return dir / "jet.h5";
}

}  // namespace

TEST_CASE("a field written by XdmfFieldWriter is loaded and sampled exactly", "[one_way]") {
  const auto h5 = write_field("load");
  OneWayField last = OneWayField::load(h5);  // the last step: the linear field
  REQUIRE(last.mesh().dim() == 2);
  REQUIRE(last.mesh().n_cells() == 40);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double err = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec3 x(u01(rng), u01(rng), 0.0);
    err = std::max(err, (last.sample(x, 0.0) - linear(x)).norm());
  }
  std::printf("one-way field: max |u_h - u| over 200 points = %.2e\n", err);
  CHECK(err < 1e-12);
  CHECK(last.sample(Vec3(1.5, 0.5, 0), 0.0).norm() == 0.0);  // outside every copy: at rest
  OneWayField first = OneWayField::load(h5, 0);
  CHECK(first.sample(Vec3(0.3, 0.4, 0), 0.0).norm() == 0.0);
  std::filesystem::remove_all(h5.parent_path());
}

TEST_CASE("copies overlap by the larger magnitude and follow their schedules", "[one_way]") {
  const auto h5 = write_field("copies");
  OneWayField f = OneWayField::load(h5);
  const Vec3 o(0.5, 0.0, 0.0);
  const int a = f.add_copy(Vec3::Zero());                                  // always on
  const int b = f.add_copy(o, {{0.1, 0.2}, {0.5, 0.6}});                    // a valve opening twice
  REQUIRE(f.n_copies() == 2);
  CHECK(f.active(a, 0.35));
  CHECK(!f.active(b, 0.05));
  CHECK(f.active(b, 0.1));
  CHECK(f.active(b, 0.15));
  CHECK(!f.active(b, 0.2));  // t_off excluded
  CHECK(f.active(b, 0.55));
  CHECK(!f.active(b, 0.7));
  // In the overlap x ∈ [0.5, 1]: copy a gives linear(x), copy b gives linear(x − o).
  int n_a = 0, n_b = 0;
  for (double x : {0.55, 0.7, 0.95, 0.99}) {
    for (double y : {0.1, 0.5, 0.9}) {
      const Vec3 p(x, y, 0.0);
      const Vec3 ua = linear(p), ub = linear(p - o);
      const Vec3 want = ua.norm() >= ub.norm() ? ua : ub;
      (ua.norm() >= ub.norm() ? n_a : n_b)++;
      CHECK((f.sample(p, 0.15) - want).norm() < 1e-12);  // both on
      CHECK((f.sample(p, 0.3) - ua).norm() < 1e-12);     // b off: a alone
    }
  }
  CHECK(n_a > 0);  // the rule was exercised both ways
  CHECK(n_b > 0);
  // Only copy b covers x ∈ (1, 1.5]: its field while on, rest while off.
  const Vec3 q(1.25, 0.5, 0.0);
  CHECK((f.sample(q, 0.55) - linear(q - o)).norm() < 1e-12);
  CHECK(f.sample(q, 0.3).norm() == 0.0);
  CHECK_THROWS_AS(f.add_copy(o, {{0.3, 0.2}}), std::invalid_argument);
  std::filesystem::remove_all(h5.parent_path());
}

TEST_CASE("missing files and datasets are input errors", "[one_way]") {
  CHECK_THROWS_AS(OneWayField::load("/nonexistent/jet.h5"), InputError);
  const auto h5 = write_field("errors");
  CHECK_THROWS_AS(OneWayField::load(h5, 7), InputError);
  CHECK_THROWS_AS(OneWayField::load(h5, -1, "vorticity"), InputError);
  CHECK_THROWS_AS(OneWayField::load(h5, -1, "pressure"), InputError);  // not 3 columns
  std::filesystem::remove_all(h5.parent_path());
}
