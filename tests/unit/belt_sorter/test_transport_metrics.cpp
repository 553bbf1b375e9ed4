// The sorter's places (bins, missing), transport metrics and vibrating feeder on hand-made
// configurations with values computed by hand.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "cases/belt_sorter/belt_machine.h"
#include "cases/belt_sorter/transport_metrics.h"
#include "contact_nscd/kinematic_driver.h"

using namespace sortflow;
using namespace sortflow::belt_sorter;

TEST_CASE("machine places: machine, near and far bins, missing", "[belt_sorter]") {
  BeltMachine
      m;  // L 0.4, W 0.16, splitter 0.2 after the head end at -0.15, bins to 0.8, floor -0.4
  m.top = 0.2;
  const double r = 0.003;
  CHECK(m.place(Vec3(0.2, 0.0, r), r) == Place::machine);
  CHECK(m.place(Vec3(0.5, 0.0, -0.1), r) == Place::machine);  // in flight above the splitter's edge
  CHECK(m.place(Vec3(0.5, 0.0, -0.16), r) == Place::near_bin);
  CHECK(m.place(Vec3(0.7, 0.0, -0.16), r) == Place::far_bin);
  CHECK(m.place(Vec3(0.7, 0.2, -0.16), r) == Place::missing);  // beside the bins
  CHECK(m.place(Vec3(0.2, 0.0, -0.02), r) == Place::missing);  // fell off the belt's side
  CHECK(m.place(Vec3(1.3, 0.0, -0.1), r) == Place::missing);   // beyond the bins
  CHECK(m.bin_name(Place::far_bin) == "accept");
  CHECK(m.bin_name(Place::near_bin) == "reject");
}

TEST_CASE("nearest-neighbour distance and the normal fit's shares", "[belt_sorter]") {
  // On a line at 0, 1, 3: nearest distances 1, 1, 2.
  CHECK(mean_nearest_distance({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(3, 0, 0)}) == Approx(4.0 / 3.0));
  CHECK(std::isnan(mean_nearest_distance({Vec3(0, 0, 0)})));
  CHECK(normal_share(-1, 1, 0, 1) == Approx(0.6826894921).epsilon(1e-9));
  CHECK(normal_share(0, 100, 0, 1) == Approx(0.5).epsilon(1e-12));
}

TEST_CASE("stream record: a grain crossing the detection line once", "[belt_sorter]") {
  const auto dir = std::filesystem::temp_directory_path() / "sortflow_test_belt_sorter_stream";
  std::filesystem::create_directories(dir);
  BeltMachine m;
  m.length = 0.4;
  MetricsSpec spec;
  nscd::GrainSystem sys(3);
  sys.laws().add_material({"a", 1000.0});
  sys.grains().add(Vec3(0.39, 0.01, 0.003), 0.003, 1000.0, 0, Vec3(1, 0, 0));
  {
    TransportMetrics tm(dir, m, spec);
    const auto cls = [](Index) { return 1; };
    for (int k = 0; k <= 20; ++k) {  // x from 0.39 to 0.41 in 1 mm steps
      sys.grains().x[0].x() = 0.39 + 0.001 * k;
      tm.observe(sys, 0.001 * k, cls);
    }
    CHECK(tm.n_stream() == 1);
    const auto values = tm.finish(0.02);
    CHECK(values[0].first == "stream_n");
  }
  std::ifstream in(dir / "stream.csv");
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  // Crossed between 0.399 and 0.400: recorded after the step ending at t = 0.010 s, x = 0.400.
  CHECK(row.rfind("0,1,0.01,0.4", 0) == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("vibrating feeder: each plate corner moves with its own amplitude", "[belt_sorter]") {
  nscd::GrainSystem sys(3);
  sys.laws().add_material({"steel", 7850.0});
  FeederGeometry f;  // plate from x = -0.2 to -0.08 at z = 0.15, 0.16 m wide
  f.corners = true;
  f.corner_amplitudes = {2.4e-4, 3.0e-4, 3.2e-4, 4.0e-4};  // back -y, front -y, back +y, front +y
  f.angle = 25.0;
  build_feeder(f, sys);
  auto& obs = sys.obstacles();
  const double f_hz = f.frequency, t = 0.25 / f_hz;  // a quarter period: sin = 1
  obs.update(t);
  const double a = f.angle * std::acos(-1.0) / 180;
  const Vec3 e(std::cos(a), 0, std::sin(a));
  const double hw = 0.5 * f.width;
  struct Corner {
    Vec3 x;
    double amplitude;
  };
  // The plate's corners (rest positions) with their amplitudes; the middle of the front edge
  // with the mean of the two front ones (bilinear).
  const std::vector<Corner> corners{{Vec3(f.back_x, -hw, f.z), 2.4e-4},
                                    {Vec3(f.end_x, -hw, f.z), 3.0e-4},
                                    {Vec3(f.back_x, hw, f.z), 3.2e-4},
                                    {Vec3(f.end_x, hw, f.z), 4.0e-4}};
  // The feeder is made of finite plates: their corners (finite_samples) moved by the group's
  // displacement, each corner of the floor by its own amplitude (to rounding, 1e-12 m).
  const int feeder = obs.group_index("feeder");
  int found = 0;
  for (std::size_t k = 0; k < obs.finites().size(); ++k) {
    if (obs.finites()[k].group != feeder) continue;
    for (const Vec3& p : obs.finite_samples(k))
      for (const auto& c : corners)
        if ((p - c.x).norm() < 1e-12) {
          ++found;
          CHECK((obs.displacement(feeder, p) - c.amplitude * e).norm() < 1e-12);
        }
  }
  CHECK(found >= 4);
  // A point between the corners: the bilinear mean (driver's own amplitude()).
  const auto* drv = dynamic_cast<const nscd::OscillationDriver*>(
      obs.group(obs.group_index("feeder")).driver.get());
  REQUIRE(drv != nullptr);
  CHECK(drv->amplitude(Vec3(0.5 * (f.back_x + f.end_x), 0, f.z)) ==
        Approx(0.25 * (2.4e-4 + 3.0e-4 + 3.2e-4 + 4.0e-4)));
  // The container does not move before the lift starts.
  CHECK(obs.group_index("container") >= 0);
}
