// bench_point_location: point-location throughput on a ≈100k-tetrahedron mesh.
//
// Random points in the box, located with the binned grid (cold queries) and by walking
// from the cell of a nearby previous point (the coupling's per-step pattern: a grain
// moved a little). Prints a table and
//   RESULT point_location tets=… queries=… grid_mqps=… walk_mqps=… build_s=…
// Usage: bench_point_location [--n N] [--queries Q]   (mesh N×N×N hexes split in 6 tets)
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "core/point_locator.h"

using namespace sortflow;
using clk = std::chrono::steady_clock;

int main(int argc, char** argv) {
  int n = 26;
  long queries = 4000000;
  for (int i = 1; i + 1 < argc; ++i) {
    if (!std::strcmp(argv[i], "--n")) n = std::stoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--queries")) queries = std::stol(argv[i + 1]);
  }
  Mesh mesh = make_box_mesh(3, {n, n, n - 1}, Vec3(0.33, 0.35, 0.33));
  auto t0 = clk::now();
  PointLocator loc(mesh);
  double build_s = std::chrono::duration<double>(clk::now() - t0).count();

  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(0, 0.33), uy(0, 0.35), uz(0, 0.33), du(-0.004, 0.004);
  std::vector<Vec3> pts(queries);
  for (auto& p : pts) p = Vec3(ux(rng), uy(rng), uz(rng));

  t0 = clk::now();
  long found = 0;
  std::vector<Index> cell(queries);
  for (long q = 0; q < queries; ++q) {
    auto r = loc.locate(pts[q]);
    cell[q] = r.cell;
    found += r.found();
  }
  double grid_s = std::chrono::duration<double>(clk::now() - t0).count();

  // Move every point a little (≤ 4 mm, about a third of a cell) and walk from its cell.
  for (auto& p : pts) {
    p += Vec3(du(rng), du(rng), du(rng));
    p = p.cwiseMax(Vec3(0, 0, 0)).cwiseMin(Vec3(0.33, 0.35, 0.33));
  }
  t0 = clk::now();
  long found_walk = 0;
  for (long q = 0; q < queries; ++q) found_walk += loc.walk(cell[q] >= 0 ? cell[q] : 0, pts[q]).found();
  double walk_s = std::chrono::duration<double>(clk::now() - t0).count();

  double grid_mqps = queries / grid_s / 1e6, walk_mqps = queries / walk_s / 1e6;
  std::printf("%-28s %14s\n", "quantity", "value");
  std::printf("%-28s %14zu\n", "tetrahedra", mesh.n_cells());
  std::printf("%-28s %14zu\n", "bins", loc.n_bins());
  std::printf("%-28s %14.2f\n", "cells per bin (mean)", loc.mean_candidates());
  std::printf("%-28s %14.3f\n", "build (s)", build_s);
  std::printf("%-28s %14ld\n", "queries", queries);
  std::printf("%-28s %14.2f\n", "grid locate (M/s)", grid_mqps);
  std::printf("%-28s %14.2f\n", "walk from last cell (M/s)", walk_mqps);
  std::printf("%-28s %14ld / %ld\n", "found (grid / walk)", found, found_walk);
  std::printf("RESULT point_location tets=%zu queries=%ld grid_mqps=%.2f walk_mqps=%.2f build_s=%.3f\n",
              mesh.n_cells(), queries, grid_mqps, walk_mqps, build_s);
  return found == queries && found_walk == queries ? 0 : 1;
}
