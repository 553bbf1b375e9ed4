// Quadrature rules on simplices, in barycentric coordinates, weights summing to 1 (multiply
// by the simplex measure).
//
//   simplex_rule(d, 2): degree 2 — 2-point Gauss on segments (degree 3), 3 interior points on
//                       triangles, the 4-point rule on tetrahedra (Keast 1986).
//   simplex_rule(d, 4): for error norms — 3-point Gauss (segment, degree 5), the 6-point
//                       Dunavant rule (triangle, degree 4), the 5-point degree-3 rule
//                       (tetrahedron, one negative weight).
#pragma once

#include <array>
#include <cmath>
#include <vector>

namespace sortflow::fluid {

struct QuadraturePoint {
  std::array<double, 4> bary{};  ///< λ_0..λ_d
  double weight = 0.0;
};

/// A rule on the d-simplex (d = 1, 2, 3) of the given accuracy class (2 or 4).
inline std::vector<QuadraturePoint> simplex_rule(int d, int degree) {
  std::vector<QuadraturePoint> q;
  auto add = [&](std::array<double, 4> l, double w) { q.push_back({l, w}); };
  if (d == 1) {
    if (degree <= 3) {
      const double a = 0.5 - 0.5 / std::sqrt(3.0);
      add({a, 1 - a, 0, 0}, 0.5);
      add({1 - a, a, 0, 0}, 0.5);
    } else {
      const double a = 0.5 - 0.5 * std::sqrt(0.6);
      add({a, 1 - a, 0, 0}, 5.0 / 18);
      add({0.5, 0.5, 0, 0}, 8.0 / 18);
      add({1 - a, a, 0, 0}, 5.0 / 18);
    }
  } else if (d == 2) {
    if (degree <= 2) {
      add({2.0 / 3, 1.0 / 6, 1.0 / 6, 0}, 1.0 / 3);
      add({1.0 / 6, 2.0 / 3, 1.0 / 6, 0}, 1.0 / 3);
      add({1.0 / 6, 1.0 / 6, 2.0 / 3, 0}, 1.0 / 3);
    } else {
      const double a = 0.445948490915965, wa = 0.223381589678011;
      const double b = 0.091576213509771, wb = 0.109951743655322;
      add({a, a, 1 - 2 * a, 0}, wa);
      add({a, 1 - 2 * a, a, 0}, wa);
      add({1 - 2 * a, a, a, 0}, wa);
      add({b, b, 1 - 2 * b, 0}, wb);
      add({b, 1 - 2 * b, b, 0}, wb);
      add({1 - 2 * b, b, b, 0}, wb);
    }
  } else {
    if (degree <= 2) {
      const double a = 0.5854101966249685, b = 0.1381966011250105;
      add({a, b, b, b}, 0.25);
      add({b, a, b, b}, 0.25);
      add({b, b, a, b}, 0.25);
      add({b, b, b, a}, 0.25);
    } else {
      add({0.25, 0.25, 0.25, 0.25}, -0.8);
      const double a = 0.5, b = 1.0 / 6;
      add({a, b, b, b}, 0.45);
      add({b, a, b, b}, 0.45);
      add({b, b, a, b}, 0.45);
      add({b, b, b, a}, 0.45);
    }
  }
  return q;
}

}  // namespace sortflow::fluid
