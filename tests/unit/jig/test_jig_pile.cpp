// The jig pile's cache with rigid clusters (jig_pile.h): the key tells sphere and cluster piles
// (and different shapes) apart, the cluster columns round-trip exactly, five-column sphere
// files still load, and the draw reaches each species' mass with clusters.
#include <catch2/catch.hpp>

#include <unistd.h>
#include <cmath>
#include <filesystem>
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
