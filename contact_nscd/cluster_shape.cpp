// Mass properties of unions of spheres and the shape library (see cluster_shape.h).
#include "contact_nscd/cluster_shape.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

namespace sortflow::nscd {

namespace {

constexpr double pi = std::numbers::pi;

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void check_members(const Members& m, const std::string& what) {
  if (m.empty()) throw std::invalid_argument(what + ": needs at least one member sphere");
  for (std::size_t i = 0; i < m.size(); ++i) {
    const auto& s = m[i];
    const std::string who = what + ": member " + std::to_string(i + 1);
    if (!s.centre.allFinite())
      throw std::invalid_argument(who + ": centre must be finite, got (" + fmt(s.centre.x()) +
                                  ", " + fmt(s.centre.y()) + ", " + fmt(s.centre.z()) + ")");
    if (!std::isfinite(s.radius) || !(s.radius > 0))
      throw std::invalid_argument(who + ": radius must be finite and > 0, got " + fmt(s.radius));
  }
}

/// Gauss–Legendre nodes and weights on [0, 1] (Newton on the Legendre recurrence).
struct GaussRule {
  std::vector<double> x, w;
  explicit GaussRule(int n) : x(n), w(n) {
    for (int i = 0; i < (n + 1) / 2; ++i) {
      double z = std::cos(pi * (i + 0.75) / (n + 0.5)), dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = 0;
        for (int k = 1; k <= n; ++k) {
          const double p2 = p1;
          p1 = p0;
          p0 = ((2 * k - 1) * z * p1 - (k - 1) * p2) / k;
        }
        dp = n * (z * p0 - p1) / (z * z - 1);
        const double dz = p0 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      const double wi = 2 / ((1 - z * z) * dp * dp);
      x[i] = 0.5 * (1 - z);
      x[n - 1 - i] = 0.5 * (1 + z);
      w[i] = w[n - 1 - i] = 0.5 * wi;
    }
  }
};

/// A unit vector orthogonal to the unit vector p (deterministic).
Vec3 orthogonal(const Vec3& p) {
  const Vec3 a = std::abs(p.x()) < 0.6 ? Vec3::UnitX() : Vec3::UnitY();
  return (a - a.dot(p) * p).normalized();
}

/// Accumulated boundary integrals of the divergence-theorem quadrature.
struct FluxSums {
  double area = 0, volume = 0;
  Vec3 first = Vec3::Zero();
  Mat3 second = Mat3::Zero();
  void add(const FluxSums& o) {
    area += o.area;
    volume += o.volume;
    first += o.first;
    second += o.second;
  }
};

/// The cap of a member sphere inside another ball: {ω : ω·axis > c}.
struct Cap {
  Vec3 axis;  // in the sphere's polar frame (e1, e2, pole)
  double c;
};

/// A member sphere's polar frame and its caps in it.
struct PolarFrame {
  Vec3 pole, e1, e2;
  std::vector<Cap> caps;
};

/// Angular distance of the unit direction p (and of -p) from the circle of a cap.
double pole_clearance(const Vec3& p, const std::vector<Vec3>& axes, const std::vector<double>& cs) {
  double best = pi;
  for (std::size_t j = 0; j < axes.size(); ++j) {
    const double beta = std::acos(std::clamp(p.dot(axes[j]), -1.0, 1.0));
    const double alpha = std::acos(cs[j]);
    best = std::min({best, std::abs(beta - alpha), std::abs(pi - beta - alpha)});
  }
  return best;
}

/// The pole farthest from every cap circle (and its antipode), among the cap axes and a fixed
/// set of directions, and the caps (world-frame axes, cos α) in its frame.
PolarFrame polar_frame(const std::vector<Vec3>& axes, const std::vector<double>& cs) {
  static const std::array<Vec3, 13> fixed = {
      Vec3(1, 0, 0),  Vec3(0, 1, 0),  Vec3(0, 0, 1), Vec3(1, 1, 1),  Vec3(1, -1, 1),
      Vec3(-1, 1, 1), Vec3(1, 1, -1), Vec3(1, 2, 3), Vec3(3, -1, 2), Vec3(-2, 3, 1),
      Vec3(0, 1, 2),  Vec3(2, 0, 1),  Vec3(1, 2, 0)};
  PolarFrame f;
  f.pole = Vec3::UnitZ();
  double clear = -1;
  auto consider = [&](const Vec3& v) {
    const Vec3 p = v.normalized();
    const double c = pole_clearance(p, axes, cs);
    if (c > clear + 1e-12) {
      clear = c;
      f.pole = p;
    }
  };
  for (const auto& a : axes) consider(a);
  for (const auto& v : fixed) consider(v);
  f.e1 = orthogonal(f.pole);
  f.e2 = f.pole.cross(f.e1);
  for (std::size_t j = 0; j < axes.size(); ++j)
    f.caps.push_back({Vec3(axes[j].dot(f.e1), axes[j].dot(f.e2), axes[j].dot(f.pole)), cs[j]});
  return f;
}

/// An azimuth where the azimuthal integrand is not analytic: a square root (root) or a kink.
struct Break {
  double phi;
  bool root;
};

/// Breakpoints in φ ∈ [0, 2π), sorted, coincident ones merged: meridians tangent to a cap
/// circle (the arc ends of that cap behave like square roots there; kept even when the tangent
/// point is covered by another cap, since the singularity then still limits the rule on a
/// neighbouring piece), and meridians through exposed intersection points of two circles (kinks).
std::vector<Break> azimuth_breakpoints(const std::vector<Cap>& caps) {
  const std::size_t n_caps = caps.size();
  auto exposed = [&](const Vec3& w, std::size_t skip1, std::size_t skip2) {
    for (std::size_t j = 0; j < n_caps; ++j)
      if (j != skip1 && j != skip2 && w.dot(caps[j].axis) > caps[j].c + 1e-9) return false;
    return true;
  };
  std::vector<Break> brk;
  for (const auto& cap : caps) {
    const Vec3& u = cap.axis;
    const double s2 = u.x() * u.x() + u.y() * u.y();
    if (s2 < 1e-24) continue;  // circle centred on the pole: a parallel of latitude
    // Tangent meridians: A(φ)² = (u·e_φ)² + u_z² = c², i.e. cos²(φ - γ) = (c² - u_z²) / s².
    const double k2 = (cap.c * cap.c - u.z() * u.z()) / s2;
    if (k2 < 0 || k2 > 1) continue;
    const double gamma = std::atan2(u.y(), u.x()), k = std::sqrt(k2);
    for (double ang : {std::acos(k), std::acos(-k)})
      for (double sg : {1.0, -1.0}) {
        const double phi = gamma + sg * ang;
        // The tangent point, the nearest (c > 0) or farthest (c < 0) point of the meridian's
        // great circle from the cap axis, is on this half meridian (θ in [0, π]) when its e_φ
        // component (a or -a) is >= 0; otherwise it belongs to the meridian φ + π.
        const double a = u.x() * std::cos(phi) + u.y() * std::sin(phi);
        if ((cap.c < 0 ? -a : a) >= 0) brk.push_back({phi, true});
      }
  }
  for (std::size_t j = 0; j < n_caps; ++j)
    for (std::size_t k = j + 1; k < n_caps; ++k) {
      // ω = a_j u_j + a_k u_k ± t u_j × u_k on both circles (ω·u_j = c_j, ω·u_k = c_k, |ω| = 1).
      const Vec3 &uj = caps[j].axis, &uk = caps[k].axis;
      const double g = uj.dot(uk), det = 1 - g * g;
      if (det < 1e-14) continue;  // (nearly) parallel or identical circles: no crossing
      const double cj = caps[j].c, ck = caps[k].c;
      const double aj = (cj - g * ck) / det, ak = (ck - g * cj) / det;
      const Vec3 base = aj * uj + ak * uk, cr = uj.cross(uk);
      const double t2 = (1 - base.dot(base)) / cr.squaredNorm();
      if (t2 < 0) continue;
      for (double sg : {1.0, -1.0}) {
        const Vec3 w = base + sg * std::sqrt(t2) * cr;
        if (w.allFinite() && exposed(w, j, k)) brk.push_back({std::atan2(w.y(), w.x()), false});
      }
    }
  for (auto& b : brk) {
    b.phi = std::fmod(b.phi, 2 * pi);
    if (b.phi < 0) b.phi += 2 * pi;
  }
  std::sort(brk.begin(), brk.end(), [](const Break& x, const Break& y) { return x.phi < y.phi; });
  std::vector<Break> uniq;  // a square root wins over a kink
  for (const auto& b : brk) {
    if (!uniq.empty() && b.phi - uniq.back().phi < 1e-12)
      uniq.back().root = uniq.back().root || b.root;
    else
      uniq.push_back(b);
  }
  if (uniq.size() > 1 && uniq.front().phi + 2 * pi - uniq.back().phi < 1e-12) {
    uniq.front().root = uniq.front().root || uniq.back().root;
    uniq.pop_back();
  }
  return uniq;
}

/// Azimuth nodes and weights. Without breakpoints: the periodic trapezoidal rule (4 n_azimuth
/// points). Otherwise each piece between breakpoints is bisected until every sub-piece is at
/// most π/16 long (complex singularities of the arc ends, e.g. near-tangencies, lie off the real
/// axis at distances of that order) and no longer than its distance to the nearest breakpoint
/// other than its own ends (so a singularity just outside a piece does not slow the rule down:
/// the sub-pieces are graded geometrically towards it), and each sub-piece gets n_azimuth Gauss
/// points after a map that is quadratic at a square-root end (φ - φa ∝ t²: the cosine map for
/// two such ends, t² for one) and linear otherwise.
void azimuth_rule(const std::vector<Break>& brk, const GaussRule& ga, std::vector<double>& phis,
                  std::vector<double>& weights) {
  const int na = static_cast<int>(ga.x.size());
  phis.clear();
  weights.clear();
  const long nb = static_cast<long>(brk.size());
  if (nb == 0) {
    for (int k = 0; k < 4 * na; ++k) {
      phis.push_back(2 * pi * k / (4 * na));
      weights.push_back(2 * pi / (4 * na));
    }
    return;
  }
  auto add_piece = [&](double sa, double h, bool ra, bool rb) {
    for (int ia = 0; ia < na; ++ia) {
      const double t = ga.x[ia];
      double f, df;  // φ = sa + h f(t), dφ/dt = h df(t)
      if (ra && rb) {
        f = 0.5 * (1 - std::cos(pi * t));
        df = 0.5 * pi * std::sin(pi * t);
      } else if (ra) {
        f = t * t;
        df = 2 * t;
      } else if (rb) {
        f = 1 - (1 - t) * (1 - t);
        df = 2 * (1 - t);
      } else {
        f = t;
        df = 1;
      }
      phis.push_back(sa + h * f);
      weights.push_back(ga.w[ia] * h * df);
    }
  };
  auto ext = [&](long i) {  // breakpoint i of the periodic extension
    const long m = ((i % nb) + nb) % nb;
    return brk[m].phi + 2 * pi * static_cast<double>((i - m) / nb);
  };
  std::vector<std::pair<double, double>> stack;
  for (long k = 0; k < nb; ++k) {
    const double a = ext(k), b = ext(k + 1), prev = ext(k - 1), next = ext(k + 2);
    const bool root_a = brk[k].root, root_b = brk[(k + 1) % nb].root;
    stack.assign(1, {a, b});
    while (!stack.empty()) {
      const auto [x0, x1] = stack.back();
      stack.pop_back();
      const double len = x1 - x0;
      double dist = std::min(x0 - prev, next - x1);
      if (x0 > a) dist = std::min(dist, x0 - a);
      if (x1 < b) dist = std::min(dist, b - x1);
      if (len > pi / 16 || len > dist) {
        const double mid = 0.5 * (x0 + x1);
        stack.emplace_back(mid, x1);
        stack.emplace_back(x0, mid);
        continue;
      }
      add_piece(x0, len, root_a && x0 == a, root_b && x1 == b);
    }
  }
}

/// The boundary integrals over the exposed part of sphere (b = centre - o, r): for each azimuth,
/// the caps' polar intervals (A cos(θ - δ) > c with A = |(u·e_φ, u_z)|, δ = atan2(u·e_φ, u_z))
/// are merged and the exposed arcs in between integrated with the polar Gauss rule.
FluxSums integrate_meridians(const PolarFrame& f, const Vec3& b, double r,
                             const std::vector<double>& phis, const std::vector<double>& weights,
                             const GaussRule& gp) {
  FluxSums s;
  std::vector<std::pair<double, double>> cov;
  const double r2 = r * r;
  for (std::size_t iz = 0; iz < phis.size(); ++iz) {
    const double cphi = std::cos(phis[iz]), sphi = std::sin(phis[iz]), wphi = weights[iz];
    cov.clear();
    bool all = false;
    for (const auto& cap : f.caps) {
      const double a = cap.axis.x() * cphi + cap.axis.y() * sphi, bz = cap.axis.z();
      const double amp = std::hypot(a, bz);
      if (cap.c >= amp) continue;
      if (cap.c <= -amp) {
        all = true;
        break;
      }
      const double psi = std::acos(cap.c / amp), delta = std::atan2(a, bz);
      for (int sh = -1; sh <= 1; ++sh) {
        const double lo = std::max(0.0, delta - psi + 2 * pi * sh);
        const double hi = std::min(pi, delta + psi + 2 * pi * sh);
        if (hi > lo) cov.emplace_back(lo, hi);
      }
    }
    if (all) continue;
    std::sort(cov.begin(), cov.end());
    const Vec3 ephi = cphi * f.e1 + sphi * f.e2;
    auto arc = [&](double lo, double hi) {
      const double h = hi - lo;
      for (std::size_t ip = 0; ip < gp.x.size(); ++ip) {
        const double th = lo + h * gp.x[ip];
        const double st = std::sin(th);
        const Vec3 w = st * ephi + std::cos(th) * f.pole;
        const double wt = wphi * gp.w[ip] * h * st * r2;
        const Vec3 y = b + r * w;
        const double yn = b.dot(w) + r;  // y·n
        s.area += wt;
        s.volume += wt * yn / 3;
        s.first += (wt * yn / 4) * y;
        s.second += (wt * yn / 5) * (y * y.transpose());
      }
    };
    double start = 0;
    for (const auto& [lo, hi] : cov) {
      if (lo > start) arc(start, lo);
      start = std::max(start, hi);
    }
    if (start < pi) arc(start, pi);
  }
  return s;
}

/// Integrals over the exposed part of sphere (b = centre - o, r), caps in the world frame.
FluxSums exposed_sphere_integrals(const Vec3& b, double r, const std::vector<Vec3>& axes,
                                  const std::vector<double>& cs, const GaussRule& ga,
                                  const GaussRule& gp) {
  const PolarFrame f = polar_frame(axes, cs);
  std::vector<double> phis, weights;
  azimuth_rule(azimuth_breakpoints(f.caps), ga, phis, weights);
  return integrate_meridians(f, b, r, phis, weights, gp);
}

/// The moments of one whole ball (about o, b = centre - o) as FluxSums.
FluxSums whole_ball(const Vec3& b, double r) {
  FluxSums s;
  const double v = 4.0 / 3.0 * pi * r * r * r;
  s.area = 4 * pi * r * r;
  s.volume = v;
  s.first = v * b;
  s.second = v * (b * b.transpose()) + (v * r * r / 5) * Mat3::Identity();
  return s;
}

UnionMoments from_sums(const FluxSums& s, const Vec3& o) {
  UnionMoments u;
  u.volume = s.volume;
  u.area = s.area;
  const Vec3 mean = s.first / s.volume;
  u.centroid = o + mean;
  const Mat3 q = s.second - s.volume * (mean * mean.transpose());  // ∫ y yᵀ about the centroid
  u.inertia = q.trace() * Mat3::Identity() - q;
  return u;
}

/// Slice integrals of a ball of radius R on u ∈ [u0, u1] (see the header comment).
struct Slice {
  double v, m1, m2, p;  // ∫dV, ∫u dV, ∫u² dV, ∫ρ² dV
};
Slice slice(double R, double u0, double u1) {
  const double R2 = R * R;
  auto v = [&](double u) { return R2 * u - u * u * u / 3; };
  auto m1 = [&](double u) { return R2 * u * u / 2 - u * u * u * u / 4; };
  auto m2 = [&](double u) { return R2 * u * u * u / 3 - std::pow(u, 5) / 5; };
  auto p = [&](double u) { return R2 * R2 * u - 2 * R2 * u * u * u / 3 + std::pow(u, 5) / 5; };
  return {pi * (v(u1) - v(u0)), pi * (m1(u1) - m1(u0)), pi * (m2(u1) - m2(u0)),
          0.5 * pi * (p(u1) - p(u0))};
}

UnionMoments one_sphere(const SphereMember& s) {
  UnionMoments u;
  const double r = s.radius;
  u.volume = 4.0 / 3.0 * pi * r * r * r;
  u.centroid = s.centre;
  u.inertia = (0.4 * u.volume * r * r) * Mat3::Identity();
  u.area = 4 * pi * r * r;
  return u;
}

UnionMoments two_spheres(const SphereMember& s1, const SphereMember& s2) {
  const double r1 = s1.radius, r2 = s2.radius;
  const Vec3 dv = s2.centre - s1.centre;
  const double d = dv.norm();
  if (d + r2 <= r1) return one_sphere(s1);
  if (d + r1 <= r2) return one_sphere(s2);
  if (d >= r1 + r2) {
    const UnionMoments a = one_sphere(s1), b = one_sphere(s2);
    UnionMoments u;
    u.volume = a.volume + b.volume;
    u.centroid = (a.volume * a.centroid + b.volume * b.centroid) / u.volume;
    u.area = a.area + b.area;
    u.inertia = a.inertia + b.inertia;
    for (const auto* m : {&a, &b}) {
      const Vec3 y = m->centroid - u.centroid;
      u.inertia += m->volume * (y.squaredNorm() * Mat3::Identity() - y * y.transpose());
    }
    return u;
  }
  const Vec3 e = dv / d;
  const double a = (d * d + (r1 - r2) * (r1 + r2)) / (2 * d);
  const Slice b1 = slice(r1, -r1, a), b2 = slice(r2, a - d, r2);
  const double v = b1.v + b2.v;
  const double m1 = b1.m1 + b2.m1 + d * b2.v;                      // ∫x dV
  const double m2 = b1.m2 + b2.m2 + 2 * d * b2.m1 + d * d * b2.v;  // ∫x² dV
  const double xc = m1 / v;
  const double ja = b1.p + b2.p, jt = (m2 - v * xc * xc) + 0.5 * ja;
  UnionMoments u;
  u.volume = v;
  u.centroid = s1.centre + xc * e;
  u.inertia = ja * (e * e.transpose()) + jt * (Mat3::Identity() - e * e.transpose());
  u.area = 2 * pi * r1 * (r1 + a) + 2 * pi * r2 * (r2 + d - a);
  return u;
}

}  // namespace

UnionMoments union_moments_quadrature(const Members& m, const MassQuadrature& q) {
  check_members(m, "cluster");
  if (q.n_azimuth < 2 || q.n_polar < 2)
    throw std::invalid_argument("cluster quadrature: n_azimuth and n_polar must be >= 2");
  const GaussRule ga(q.n_azimuth), gp(q.n_polar);
  // Origin: the r³-weighted mean of the centres (keeps the moments well conditioned).
  Vec3 o = Vec3::Zero();
  double wsum = 0;
  for (const auto& s : m) {
    const double w = s.radius * s.radius * s.radius;
    o += w * s.centre;
    wsum += w;
  }
  o /= wsum;
  FluxSums total;
  std::vector<Vec3> axes;
  std::vector<double> cs;
  const std::size_t n = m.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double ri = m[i].radius;
    axes.clear();
    cs.clear();
    bool buried = false;
    for (std::size_t j = 0; j < n && !buried; ++j) {
      if (j == i) continue;
      const double rj = m[j].radius;
      const Vec3 dv = m[j].centre - m[i].centre;
      const double d = dv.norm();
      if (d <= 1e-14 * (ri + rj)) {  // concentric: the larger (or the first of equals) counts
        if (rj > ri || (rj == ri && j < i)) buried = true;
        continue;
      }
      const double c = (d * d + (ri - rj) * (ri + rj)) / (2 * d * ri);
      if (c <= -1) buried = true;  // inside ball j
      if (c <= -1 || c >= 1) continue;
      axes.push_back(dv / d);
      cs.push_back(c);
    }
    if (buried) continue;
    const Vec3 b = m[i].centre - o;
    total.add(axes.empty() ? whole_ball(b, ri) : exposed_sphere_integrals(b, ri, axes, cs, ga, gp));
  }
  return from_sums(total, o);
}

UnionMoments union_moments(const Members& m, const MassQuadrature& q) {
  check_members(m, "cluster");
  if (m.size() == 1) return one_sphere(m[0]);
  if (m.size() == 2) return two_spheres(m[0], m[1]);
  return union_moments_quadrature(m, q);
}

double projected_area(const Members& m, const Vec3& direction) {
  assert(direction.squaredNorm() > 0);
  const Vec3 d = direction.normalized();
  const Vec3 e1 = orthogonal(d), e2 = d.cross(e1);
  const std::size_t n = m.size();
  std::vector<double> px(n), py(n);
  for (std::size_t i = 0; i < n; ++i) {
    px[i] = m[i].centre.dot(e1);
    py[i] = m[i].centre.dot(e2);
  }
  // Union of disks by Green's theorem: A = 1/2 Σ over exposed arcs of
  // [r² Δθ + r cx Δsin θ - r cy Δcos θ].
  double area = 0;
  std::vector<std::pair<double, double>> cov;
  for (std::size_t i = 0; i < n; ++i) {
    const double ri = m[i].radius;
    bool buried = false;
    cov.clear();
    for (std::size_t j = 0; j < n && !buried; ++j) {
      if (j == i) continue;
      const double rj = m[j].radius, dx = px[j] - px[i], dy = py[j] - py[i];
      const double dd = std::hypot(dx, dy);
      if (dd <= 1e-14 * (ri + rj)) {
        if (rj > ri || (rj == ri && j < i)) buried = true;
        continue;
      }
      const double c = (dd * dd + (ri - rj) * (ri + rj)) / (2 * dd * ri);
      if (c <= -1) buried = true;
      if (c <= -1 || c >= 1) continue;
      const double mid = std::atan2(dy, dx), half = std::acos(c);
      double lo = mid - half, hi = mid + half;  // within (-2π, 2π)
      if (lo < -pi) {
        cov.emplace_back(lo + 2 * pi, pi);
        lo = -pi;
      }
      if (hi > pi) {
        cov.emplace_back(-pi, hi - 2 * pi);
        hi = pi;
      }
      cov.emplace_back(lo, hi);
    }
    if (buried) continue;
    if (cov.empty()) {
      area += pi * ri * ri;
      continue;
    }
    std::sort(cov.begin(), cov.end());
    auto arc = [&](double t0, double t1) {
      area += 0.5 * (ri * ri * (t1 - t0) + ri * px[i] * (std::sin(t1) - std::sin(t0)) -
                     ri * py[i] * (std::cos(t1) - std::cos(t0)));
    };
    double start = -pi;
    for (const auto& [lo, hi] : cov) {
      if (lo > start) arc(start, lo);
      start = std::max(start, hi);
    }
    if (start < pi) arc(start, pi);
  }
  return area;
}

Vec3 ProjectedAreaTable::node_direction(int n, int face, int i, int j) {
  auto warp = [n](int k) {
    const double sigma = -1 + 2.0 * k / (n - 1);
    return sigma * std::abs(sigma);
  };
  Vec3 d;
  d[face] = 1;
  d[(face + 1) % 3] = warp(i);
  d[(face + 2) % 3] = warp(j);
  return d.normalized();
}

ProjectedAreaTable::ProjectedAreaTable(const Members& members, int n) : n_(n), area_(3 * n * n) {
  if (n < 3 || n % 2 == 0)
    throw std::invalid_argument("projected-area table: n_projection must be odd and >= 3, got " +
                                std::to_string(n));
  for (int f = 0; f < 3; ++f)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        area_[(f * n + i) * n + j] = projected_area(members, node_direction(n, f, i, j));
}

double ProjectedAreaTable::operator()(const Vec3& d) const {
  const Vec3 a = d.cwiseAbs();
  const int f = a.x() >= a.y() ? (a.x() >= a.z() ? 0 : 2) : (a.y() >= a.z() ? 1 : 2);
  assert(a[f] > 0);
  const double inv = 1 / d[f];  // the sign folds -d onto d
  auto unwarp = [](double u) { return u < 0 ? -std::sqrt(-u) : std::sqrt(u); };
  const double h = 0.5 * (n_ - 1);
  const double fs = std::clamp((unwarp(d[(f + 1) % 3] * inv) + 1) * h, 0.0, n_ - 1.0);
  const double ft = std::clamp((unwarp(d[(f + 2) % 3] * inv) + 1) * h, 0.0, n_ - 1.0);
  const int i = std::min(static_cast<int>(fs), n_ - 2), j = std::min(static_cast<int>(ft), n_ - 2);
  const double wa = fs - i, wb = ft - j;
  const double* r0 = &area_[(f * n_ + i) * n_ + j];
  const double* r1 = r0 + n_;
  return (1 - wa) * ((1 - wb) * r0[0] + wb * r0[1]) + wa * ((1 - wb) * r1[0] + wb * r1[1]);
}

double ClusterShape::crosswise_sphericity(const Vec3& direction_body) const {
  return 0.25 * pi * equivalent_diameter * equivalent_diameter / projection(direction_body);
}

ClusterShape make_cluster_shape(std::string name, const Members& members, const MassQuadrature& q) {
  check_members(members, "shape '" + name + "'");
  ClusterShape shape;
  shape.name = std::move(name);
  const UnionMoments um = union_moments(members, q);
  // Principal frame: eigenvectors of the inertia tensor, ascending moments.
  Eigen::SelfAdjointEigenSolver<Mat3> eig(um.inertia);
  Mat3 rot = eig.eigenvectors();
  // Sign convention (deterministic, independent of the input frame for asymmetric shapes):
  // each of the first two axes points to where the members' third moment is positive, with
  // a fallback on the largest component; the third axis completes a right-handed frame.
  double scale = 0;
  for (const auto& s : members) scale = std::max(scale, (s.centre - um.centroid).norm() + s.radius);
  for (int k = 0; k < 2; ++k) {
    const Vec3 e = rot.col(k);
    double skew = 0, norm = 0;
    for (const auto& s : members) {
      const double r3 = s.radius * s.radius * s.radius, x = e.dot(s.centre - um.centroid);
      skew += r3 * x * x * x;
      norm += r3 * scale * scale * scale;
    }
    bool flip = skew < 0;
    if (std::abs(skew) <= 1e-9 * norm) {
      int big = 0;
      e.cwiseAbs().maxCoeff(&big);
      flip = e[big] < 0;
    }
    if (flip) rot.col(k) = -e;
  }
  rot.col(2) = rot.col(0).cross(rot.col(1));
  shape.input_centroid = um.centroid;
  shape.body_to_input = rot;
  shape.inertia = eig.eigenvalues();
  shape.volume = um.volume;
  shape.area = um.area;
  Members body;
  for (const auto& s : members) {
    const Vec3 x = rot.transpose() * (s.centre - um.centroid);
    shape.offsets.push_back(x);
    shape.radii.push_back(s.radius);
    shape.bounding_radius = std::max(shape.bounding_radius, x.norm() + s.radius);
    body.push_back({x, s.radius});
  }
  shape.equivalent_diameter = std::cbrt(6 * shape.volume / pi);
  shape.sphericity = pi * shape.equivalent_diameter * shape.equivalent_diameter / shape.area;
  shape.projection = ProjectedAreaTable(body, q.n_projection);
  return shape;
}

// ---- generators ------------------------------------------------------------------------------

namespace {

void require(bool ok, const std::string& msg) {
  if (!ok) throw std::invalid_argument(msg);
}
bool positive(double v) {
  return std::isfinite(v) && v > 0;
}

/// Uniform double in [0, 1) from the generator's bits (same sequence on every platform).
double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

/// Distance from a point p strictly inside the ellipsoid Σ x_k²/a_k² <= 1 to its surface: the
/// nearest surface point is x_k = a_k² p_k / (a_k² + λ) with λ in (-a_min², 0] the root of
/// Σ (a_k p_k / (a_k² + λ))² = 1 (bisection).
double distance_to_ellipsoid(Vec3 p, const Vec3& a) {
  int kmin = 0;
  a.minCoeff(&kmin);
  if (std::abs(p[kmin]) < 1e-9 * a[kmin]) p[kmin] = 1e-9 * a[kmin];  // the degenerate case
  auto f = [&](double lam) {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double t = a[k] * p[k] / (a[k] * a[k] + lam);
      s += t * t;
    }
    return s - 1;
  };
  double lo = -a[kmin] * a[kmin], hi = 0;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * a[kmin] * a[kmin]; ++it) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0 ? lo : hi) = mid;
  }
  Vec3 x;
  for (int k = 0; k < 3; ++k) x[k] = a[k] * a[k] * p[k] / (a[k] * a[k] + hi);
  return (x - p).norm();
}

}  // namespace

Members cylinder_members(double length, double diameter, int n_spheres) {
  const std::string w = "cylinder";
  require(positive(diameter), w + ": diameter must be > 0, got " + fmt(diameter));
  require(std::isfinite(length) && length >= diameter,
          w + ": length must be >= diameter (" + fmt(diameter) + "), got " + fmt(length));
  require(n_spheres >= 1, w + ": spheres must be >= 1, got " + std::to_string(n_spheres));
  const double r = 0.5 * diameter, span = length - diameter;
  if (n_spheres == 1) {
    require(span <= 1e-12 * diameter, w + ": one sphere needs length == diameter, got length " +
                                          fmt(length) + ", diameter " + fmt(diameter));
    return {{Vec3::Zero(), r}};
  }
  const double spacing = span / (n_spheres - 1);
  require(spacing <= diameter,
          w + ": " + std::to_string(n_spheres) + " spheres are " + fmt(spacing) +
              " apart, more than the diameter " + fmt(diameter) +
              " (they would not touch); use at least " +
              std::to_string(static_cast<int>(std::ceil(span / diameter)) + 1) + " spheres");
  Members m;
  for (int k = 0; k < n_spheres; ++k) m.push_back({Vec3(0, 0, -0.5 * span + k * spacing), r});
  return m;
}

Members plate_members(double a, double b, double c, double max_spacing) {
  const std::string w = "plate";
  require(positive(c), w + ": thickness c must be > 0, got " + fmt(c));
  require(std::isfinite(a) && a >= c, w + ": a must be >= c (" + fmt(c) + "), got " + fmt(a));
  require(std::isfinite(b) && b >= c, w + ": b must be >= c (" + fmt(c) + "), got " + fmt(b));
  require(std::isfinite(max_spacing) && max_spacing > 0 && max_spacing <= 1,
          w + ": max_spacing must be in (0, 1], got " + fmt(max_spacing));
  auto count = [&](double side) {
    // 1e-9: a side that is an exact multiple of the spacing does not get an extra sphere.
    return static_cast<int>(std::ceil((side - c) / (max_spacing * c) - 1e-9)) + 1;
  };
  const int na = count(a), nb = count(b);
  auto pos = [&](double side, int n, int k) {
    return n == 1 ? 0.0 : -0.5 * (side - c) + k * (side - c) / (n - 1);
  };
  Members m;
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j) m.push_back({Vec3(pos(a, na, i), pos(b, nb, j), 0), 0.5 * c});
  return m;
}

Members fragment_members(std::uint64_t seed, int n_spheres, const Vec3& semi_axes,
                         double target_volume, const MassQuadrature& q) {
  const std::string w = "fragment";
  require(n_spheres >= 1, w + ": spheres must be >= 1, got " + std::to_string(n_spheres));
  for (int k = 0; k < 3; ++k)
    require(positive(semi_axes[k]), w + ": semi-axes must be > 0, got " + fmt(semi_axes[k]) +
                                        " on axis " + std::to_string(k));
  require(std::isfinite(target_volume) && target_volume >= 0,
          w + ": target volume must be >= 0, got " + fmt(target_volume));
  std::mt19937_64 rng(seed);
  const int n_cand = std::clamp(80 * n_spheres, 600, 2400);
  std::vector<Vec3> cand;
  std::vector<double> rad;
  const double amin = semi_axes.minCoeff();
  while (static_cast<int>(cand.size()) < n_cand) {
    Vec3 u;
    for (int k = 0; k < 3; ++k) u[k] = 2 * uniform01(rng) - 1;
    const double factor = 0.55 + 0.4 * uniform01(rng);
    if (u.squaredNorm() >= 1) continue;
    const Vec3 p = u.cwiseProduct(semi_axes);
    const double dist = distance_to_ellipsoid(p, semi_axes);
    if (dist < 0.05 * amin) continue;
    cand.push_back(p);
    rad.push_back(factor * dist);
  }
  std::vector<char> covered(n_cand, 0), used(n_cand, 0);
  Members m;
  for (int step = 0; step < n_spheres; ++step) {
    int best = -1;
    long best_gain = -1;
    double best_r = 0;
    for (int c = 0; c < n_cand; ++c) {
      if (used[c]) continue;
      bool attached = m.empty();
      for (const auto& s : m)
        if ((cand[c] - s.centre).norm() <= rad[c] + s.radius - 0.25 * std::min(rad[c], s.radius)) {
          attached = true;
          break;
        }
      if (!attached) continue;
      long gain = 0;
      const double r2 = rad[c] * rad[c];
      for (int k = 0; k < n_cand; ++k)
        if (!covered[k] && (cand[k] - cand[c]).squaredNorm() < r2) ++gain;
      if (gain > best_gain || (gain == best_gain && rad[c] > best_r)) {
        best = c;
        best_gain = gain;
        best_r = rad[c];
      }
    }
    require(best >= 0, w + ": could not attach sphere " + std::to_string(step + 1));
    used[best] = 1;
    for (int k = 0; k < n_cand; ++k)
      if ((cand[k] - cand[best]).squaredNorm() < rad[best] * rad[best]) covered[k] = 1;
    m.push_back({cand[best], rad[best]});
  }
  if (target_volume > 0) {
    const double s = std::cbrt(target_volume / union_moments(m, q).volume);
    for (auto& x : m) {
      x.centre *= s;
      x.radius *= s;
    }
  }
  return m;
}

Members members_from_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open shape file '" + path + "'");
  Members m;
  std::string line;
  int lineno = 0;
  bool header = false;
  auto trim = [](std::string s) {
    const auto a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  };
  while (std::getline(in, line)) {
    ++lineno;
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (const auto h = line.find('#'); h != std::string::npos) line.erase(h);
    line = trim(line);
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(trim(x));
    if (!line.empty() && line.back() == ',') f.push_back("");
    if (!header) {
      std::string h;
      for (auto& x : f) {
        for (auto& ch : x) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        h += (h.empty() ? "" : ",") + x;
      }
      if (h != "x,y,z,r")
        throw std::invalid_argument(where + "expected the header x,y,z,r, got '" + line + "'");
      header = true;
      continue;
    }
    if (f.size() != 4)
      throw std::invalid_argument(where + "expected 4 values x,y,z,r, got " +
                                  std::to_string(f.size()));
    std::array<double, 4> v{};
    for (int k = 0; k < 4; ++k) {
      const char* s = f[k].c_str();
      char* end = nullptr;
      v[k] = std::strtod(s, &end);
      if (f[k].empty() || *end != '\0' || !std::isfinite(v[k]))
        throw std::invalid_argument(where + "value " + std::to_string(k + 1) + " ('" + f[k] +
                                    "') is not a finite number");
    }
    if (!(v[3] > 0)) throw std::invalid_argument(where + "radius must be > 0, got " + f[3]);
    m.push_back({Vec3(v[0], v[1], v[2]), v[3]});
  }
  if (!header) throw std::invalid_argument(path + ": empty shape file (expected x,y,z,r rows)");
  if (m.empty()) throw std::invalid_argument(path + ": no member rows after the header");
  return m;
}

Members members_from_table(const std::vector<std::array<double, 4>>& rows) {
  if (rows.empty()) throw std::invalid_argument("shape table: needs at least one row x,y,z,r");
  Members m;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    const std::string where = "shape table row " + std::to_string(i + 1) + ": ";
    for (int k = 0; k < 4; ++k)
      if (!std::isfinite(r[k]))
        throw std::invalid_argument(where + "value " + std::to_string(k + 1) + " must be finite");
    if (!(r[3] > 0)) throw std::invalid_argument(where + "radius must be > 0, got " + fmt(r[3]));
    m.push_back({Vec3(r[0], r[1], r[2]), r[3]});
  }
  return m;
}

std::string describe(const ClusterShape& s) {
  char b[320];
  std::snprintf(b, sizeof b,
                "shape %s: %d spheres, V = %.4g m3, d_eq = %.4g m, sphericity = %.4f, "
                "I/rho = (%.4g, %.4g, %.4g) m5",
                s.name.c_str(), static_cast<int>(s.size()), s.volume, s.equivalent_diameter,
                s.sphericity, s.inertia.x(), s.inertia.y(), s.inertia.z());
  return b;
}

}  // namespace sortflow::nscd
