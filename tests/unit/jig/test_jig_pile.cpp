// The jig pile's cache with rigid clusters (jig_pile.h): the key tells sphere and cluster piles
// (and different shapes) apart, the cluster columns round-trip exactly, five-column sphere
// files still load, and the draw reaches each species' mass with clusters. The deposition's
// rest criteria: the earlier one keeps its pile names, the energy criterion stops a small pile
// at rest before its time limit.
#include <catch2/catch.hpp>

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <stdexcept>

#include "cases/jig/jig_pile.h"

using namespace sortflow;
using namespace sortflow::jig;

namespace {

std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("sortflow_pile_" + std::to_string(getpid()) + "_" + name);
}

/// A spec whose light species are rods and heavy species rods (70 %) and 2-sphere dumbbells.
PileSpec cluster_spec() {
  PileSpec s;
  s.shapes.push_back(nscd::make_cluster_shape("rod", nscd::cylinder_members(16e-3, 8e-3, 3)));
  s.shapes.push_back(nscd::make_cluster_shape("short", nscd::cylinder_members(12e-3, 8e-3, 2)));
  s.light_shapes.shape = {0};
  s.light_shapes.cumulative = {1.0};
  s.heavy_shapes.shape = {0, 1};
  s.heavy_shapes.cumulative = {0.7, 1.0};
  s.mass_light = 0.05;
  s.mass_heavy = 0.4;
  return s;
}

}  // namespace

TEST_CASE("pile key: spheres keep their key, shapes change it", "[jig][pile]") {
  PileSpec spheres;
  // The key of a sphere spec is the one from before clusters existed: the cached sphere piles
  // of earlier runs are found again (checked against the previous build's pile names).
  const std::string k_spheres = pile_key(spheres);
  CHECK(k_spheres.rfind("pile_inverse_s1_", 0) == 0);
  PileSpec clusters = cluster_spec();
  clusters.mass_light = spheres.mass_light;
  clusters.mass_heavy = spheres.mass_heavy;
  const std::string k_clusters = pile_key(clusters);
  CHECK(k_clusters != k_spheres);
  PileSpec other_fraction = clusters;
  other_fraction.heavy_shapes.cumulative = {0.5, 1.0};
  CHECK(pile_key(other_fraction) != k_clusters);
  PileSpec other_shape = clusters;
  other_shape.shapes[1] = nscd::make_cluster_shape("short", nscd::cylinder_members(13e-3, 8e-3, 2));
  CHECK(pile_key(other_shape) != k_clusters);
  // shapes in the case that no species uses do not change the key
  PileSpec unused = spheres;
  unused.shapes = clusters.shapes;
  CHECK(pile_key(unused) == k_spheres);
}

TEST_CASE("draw_grains: clusters by fraction up to each species' mass", "[jig][pile]") {
  const PileSpec s = cluster_spec();
  std::vector<double> radius;
  std::vector<int> species, shape;
  draw_grains(s, radius, species, shape);
  double m[2] = {0, 0};
  int n_short = 0, n_heavy = 0;
  for (std::size_t i = 0; i < radius.size(); ++i) {
    REQUIRE(shape[i] >= 0);
    const double rho = species[i] ? s.rho_heavy : s.rho_light;
    m[species[i]] += rho * s.shapes[shape[i]].volume;
    CHECK(radius[i] == s.shapes[shape[i]].bounding_radius);
    if (species[i] == 0) CHECK(shape[i] == 0);
    if (species[i] == 1) {
      ++n_heavy;
      n_short += shape[i] == 1;
    }
  }
  // the count whose mass is closest to the target: within half the heaviest grain
  CHECK(std::abs(m[0] - s.mass_light) <= 0.5 * s.rho_light * s.shapes[0].volume);
  CHECK(std::abs(m[1] - s.mass_heavy) <= 0.5 * s.rho_heavy * s.shapes[0].volume);
  // ~190 heavy grains, 30 % short: binomial sd 0.033, 4 sd 0.13
  REQUIRE(n_heavy > 150);
  CHECK(std::abs(double(n_short) / n_heavy - 0.3) < 0.13);
}

TEST_CASE("save_pile / load_pile: clusters round-trip, sphere files still load", "[jig][pile]") {
  Pile p;
  p.x = {Vec3(0.01, 0.02, 0.03), Vec3(1.0 / 3.0, 0.1, 0.2), Vec3(0.05, 0.06, 0.07)};
  p.radius = {0.008, 0.008, 0.005};
  p.species = {0, 1, 1};
  p.shape = {0, 1, -1};
  p.q = {Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized())),
         Eigen::Quaterniond(Eigen::AngleAxisd(2.9, Vec3(-1, 0.5, 0.1).normalized())),
         Eigen::Quaterniond::Identity()};
  const std::vector<std::string> names{"rod", "short"};
  const auto file = temp_file("clusters.csv");
  save_pile(file, p, names);
  std::ifstream in(file);
  std::string header;
  std::getline(in, header);
  CHECK(header == "x,y,z,radius,species,shape,qw,qx,qy,qz");
  const Pile back = load_pile(file, names);
  REQUIRE(back.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(back.x[i] == p.x[i]);  // 17 digits: exact
    CHECK(back.radius[i] == p.radius[i]);
    CHECK(back.species[i] == p.species[i]);
    CHECK(back.shape[i] == p.shape[i]);
    CHECK(back.q[i].coeffs() == p.q[i].coeffs());
  }
  // the names map to the case's shapes: another order gives the other indices, an unknown name
  // is an error
  const Pile swapped = load_pile(file, {"short", "rod"});
  CHECK(swapped.shape == std::vector<int>{1, 0, -1});
  CHECK_THROWS_AS(load_pile(file, {"rod"}), std::runtime_error);
  std::filesystem::remove(file);

  // a pile of spheres keeps the five columns, and a file of the earlier format loads
  const auto old = temp_file("spheres.csv");
  {
    std::ofstream out(old);
    out << "x,y,z,radius,species\n0.1,0.2,0.3,0.005,0\n0.4,0.5,0.6,0.0045,1\n";
  }
  const Pile s = load_pile(old);
  REQUIRE(s.size() == 2);
  CHECK(s.x[1] == Vec3(0.4, 0.5, 0.6));
  CHECK(s.radius[1] == 0.0045);
  CHECK(s.species == std::vector<int>{0, 1});
  CHECK(s.shape == std::vector<int>{-1, -1});
  CHECK(s.q[0].coeffs() == Eigen::Quaterniond::Identity().coeffs());
  CHECK_FALSE(s.has_clusters());
  save_pile(old, s);
  std::ifstream again(old);
  std::getline(again, header);
  CHECK(header == "x,y,z,radius,species");
  std::filesystem::remove(old);
}

TEST_CASE("pile key: the rms_speed criterion keeps the key of earlier versions", "[jig][pile]") {
  // Names of piles deposited by the version before the energy criterion (main fe86b80): the full
  // and the quarter jig of cases/jig, seed 1. With rest = "rms_speed" and the other deposition
  // settings at their earlier values the spec text, hence the name, is unchanged.
  PileSpec full;
  full.rest = "rms_speed";
  CHECK(pile_key(full) == "pile_inverse_s1_e9c47c7d52d49588.csv");
  PileSpec quarter = full;
  quarter.width_x = quarter.width_z = 0.165;
  quarter.mass_light = 3.598;
  quarter.mass_heavy = 4.825;
  CHECK(pile_key(quarter) == "pile_inverse_s1_6bebb73b38f82e8c.csv");
  // every deposition setting of the energy criterion is in the key
  PileSpec energy = full;
  energy.rest = "energy";
  const std::string k = pile_key(energy);
  CHECK(k != pile_key(full));
  for (auto change : std::vector<std::function<void(PileSpec&)>>{
           [](PileSpec& s) { s.rest_energy = 0.02; }, [](PileSpec& s) { s.rest_time = 0.2; },
           [](PileSpec& s) { s.overlap_correction = "position"; }, [](PileSpec& s) { s.regions = true; },
           [](PileSpec& s) { s.dt = 4e-3; }, [](PileSpec& s) { s.max_time = 3.0; }}) {
    PileSpec other = energy;
    change(other);
    CHECK(pile_key(other) != k);
  }
}

TEST_CASE("deposit_pile: a small pile stops at rest before its time limit", "[jig][pile]") {
  // About 150 beads (d in [9, 11] mm, glass below ceramic) in a 6 x 6 cm box, deposited with the
  // settings the energy criterion is meant for (position correction, held overlaps 0.5, requeue
  // 0.2: no push-out kicks, docs/PERFORMANCE.md contact_pile).
  PileSpec s;
  s.width_x = s.width_z = 0.06;
  s.mass_light = 0.1;
  s.mass_heavy = 0.15;
  s.overlap_correction = "position";
  s.slop = 0.5;
  s.requeue = 0.2;
  s.rest = "energy";
  DepositReport rep;
  const Pile p = deposit_pile(s, {}, &rep);
  REQUIRE(!rep.history.empty());
  const DepositStatus& last = rep.last();
  // E_rest = 0.01 m g tol with the mean mass of the drawn beads
  double m = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    m += (p.species[i] ? s.rho_heavy : s.rho_light) * 4.0 / 3.0 * M_PI * std::pow(p.radius[i], 3);
  CHECK(last.ke_rest == Approx(0.01 * m / p.size() * 9.81 * s.tol).epsilon(1e-12));
  CHECK(last.at_rest);
  // a 6-layer pile falls ~3 cm and settles in well under a second; 4 s is the safety stop
  CHECK(last.t < s.max_time - 1.0);
  // the criterion: below E_rest over the last rest_time (50 steps of 2 ms), not only at the end
  const std::size_t n_hold = static_cast<std::size_t>(std::lround(s.rest_time / s.dt));
  REQUIRE(rep.history.size() > n_hold);
  for (std::size_t k = rep.history.size() - n_hold; k < rep.history.size(); ++k)
    CHECK(rep.history[k].ke_per_grain < last.ke_rest);
  // and it was moving before (the lattice falls): above E_rest at some step
  CHECK(std::any_of(rep.history.begin(), rep.history.end(), [&](const DepositStatus& d) { return d.ke_per_grain > 100 * last.ke_rest; }));
  // a pile at rest on the floor: its height is that of its solid volume at a packing fraction
  // between 0.45 (a box 6 beads wide, loose walls) and 0.66 (above random close packing), plus
  // a bead for the rough top
  double v = 0;
  for (std::size_t i = 0; i < p.size(); ++i) v += 4.0 / 3.0 * M_PI * std::pow(p.radius[i], 3);
  const double h_solid = v / (s.width_x * s.width_z);
  CHECK(p.height() > h_solid / 0.66);
  CHECK(p.height() < h_solid / 0.45 + s.d_max);
  for (std::size_t i = 0; i < p.size(); ++i) CHECK(p.x[i].y() > p.radius[i] - s.tol);
}

TEST_CASE("deposit_pile: unknown choices are refused", "[jig][pile]") {
  PileSpec s;
  s.rest = "speed";
  CHECK_THROWS_AS(deposit_pile(s), std::invalid_argument);
  s.rest = "energy";
  s.overlap_correction = "both";
  CHECK_THROWS_AS(deposit_pile(s), std::invalid_argument);
}
