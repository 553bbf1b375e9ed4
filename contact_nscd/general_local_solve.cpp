#include "contact_nscd/general_local_solve.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace sortflow::nscd {

namespace {

using Vec2 = Eigen::Vector2d;

constexpr int kScan = 64;

struct Slide {
  bool ok = false;  ///< P_n(θ) > 0 (the cone direction can press the contact)
  double pn = 0.0;
  Vec2 ut = Vec2::Zero();
  Vec2 c = Vec2::Zero();
  double g = 0.0;  ///< U_t × c
};

Slide slide_at(const LocalProblem3& p, double theta) {
  Slide s;
  s.c = Vec2(std::cos(theta), std::sin(theta));
  const Vec3 dir(1.0, p.mu * s.c.x(), p.mu * s.c.y());  // P = P_n dir
  const Vec3 wd = p.W * dir;
  if (!(wd.x() > 0.0)) return s;
  s.pn = (p.u_target - p.u_free.x()) / wd.x();
  if (!(s.pn > 0.0)) return s;
  s.ok = true;
  s.ut = Vec2(p.u_free.y() + s.pn * wd.y(), p.u_free.z() + s.pn * wd.z());
  s.g = s.ut.x() * s.c.y() - s.ut.y() * s.c.x();
  return s;
}

bool admissible(const Slide& s) {
  return s.ok && s.ut.dot(s.c) <= 0.0;
}

/// Bisection of g on [a, b] (g(a), g(b) of opposite signs, P_n > 0 at both ends); false when
/// P_n(θ) has a pole inside (the cone direction stops pressing the contact): no root there.
bool refine(const LocalProblem3& p, double a, double ga, double b, double& root) {
  for (int it = 0; it < 80 && b - a > 1e-15 * (1.0 + std::abs(a)); ++it) {
    const double m = 0.5 * (a + b);
    const Slide s = slide_at(p, m);
    if (!s.ok) return false;
    if ((s.g > 0) == (ga > 0)) {
      a = m;
      ga = s.g;
    } else {
      b = m;
    }
  }
  root = 0.5 * (a + b);
  return true;
}

/// The first admissible root of g on n_scan equal intervals from theta0.
bool scan_sliding(const LocalProblem3& p, double theta0, int n_scan, LocalSolution3& out) {
  const double step = 2.0 * std::numbers::pi / n_scan;
  Slide prev = slide_at(p, theta0);
  double prev_theta = theta0;
  for (int k = 1; k <= n_scan; ++k) {
    const double theta = theta0 + k * step;
    const Slide s = slide_at(p, theta);
    double t = prev_theta;
    if (prev.ok && s.ok &&
        (prev.g == 0.0 || ((prev.g > 0) != (s.g > 0) && refine(p, prev_theta, prev.g, theta, t)))) {
      const Slide r = slide_at(p, t);
      // a root, not the jump of a sign change across a pole of P_n: |g| at rounding level
      if (admissible(r) && std::abs(r.g) <= 1e-9 * (r.ut.norm() + 1e-300) + 1e-14) {
        out.P = Vec3(r.pn, p.mu * r.pn * r.c.x(), p.mu * r.pn * r.c.y());
        out.regime = LocalRegime::sliding;
        return true;
      }
    }
    prev = s;
    prev_theta = theta;
  }
  return false;
}

/// Whether slide s is a root of g (|g| at rounding level, not the jump across a pole of P_n)
/// that is admissible; then out is its impulse.
bool accept_root(const LocalProblem3& p, const Slide& r, LocalSolution3& out) {
  if (!(admissible(r) && std::abs(r.g) <= 1e-9 * (r.ut.norm() + 1e-300) + 1e-14)) return false;
  out.P = Vec3(r.pn, p.mu * r.pn * r.c.x(), p.mu * r.pn * r.c.y());
  out.regime = LocalRegime::sliding;
  return true;
}

/// g'(θ) at slide s = slide_at(p, θ) (s.ok): with dir' = (0, mu c'), c' = (-c_y, c_x),
/// P_n' = -P_n (W dir')_n / (W dir)_n, U_t' = P_n' (W dir)_t + P_n (W dir')_t and
/// g' = U_t' × c + U_t · c.
double slide_slope(const LocalProblem3& p, const Slide& s) {
  const Vec3 dir(1.0, p.mu * s.c.x(), p.mu * s.c.y());
  const Vec3 wd = p.W * dir;
  const Vec3 wdd = p.W * Vec3(0.0, -p.mu * s.c.y(), p.mu * s.c.x());
  const double dpn = -s.pn * wdd.x() / wd.x();
  const Vec2 dut(dpn * wd.y() + s.pn * wdd.y(), dpn * wd.z() + s.pn * wdd.z());
  return dut.x() * s.c.y() - dut.y() * s.c.x() + s.ut.dot(s.c);
}

/// Newton's iteration on g from theta0 (steps at most kMaxStep, halved while P_n(θ) <= 0):
/// true with out set when it reaches an admissible root within kNewtonIterations.
bool newton_sliding(const LocalProblem3& p, double theta0, LocalSolution3& out) {
  constexpr int kNewtonIterations = 30;
  constexpr double kMaxStep = 0.5;  // rad
  double theta = theta0;
  Slide s = slide_at(p, theta);
  if (!s.ok) return false;
  bool found = false;
  for (int it = 0; it < kNewtonIterations; ++it) {
    if (accept_root(p, s, out)) {
      // one more step from an accepted root takes θ to machine precision (as the scan's
      // bisection does), kept if it is accepted too and no worse
      if (s.g == 0.0) return true;
      found = true;
    }
    const double dg = slide_slope(p, s);
    if (!(std::abs(dg) > 0.0)) return found;
    double step = std::clamp(-s.g / dg, -kMaxStep, kMaxStep);
    Slide next = slide_at(p, theta + step);
    for (int k = 0; k < 20 && !next.ok; ++k) next = slide_at(p, theta + (step *= 0.5));
    if (found) {
      LocalSolution3 polished;
      if (next.ok && std::abs(next.g) <= std::abs(s.g) && accept_root(p, next, polished))
        out = polished;
      return true;
    }
    if (!next.ok) return false;
    theta += step;
    s = next;
  }
  return accept_root(p, s, out);
}

bool try_sliding(const LocalProblem3& p, LocalSolution3& out) {
  // From the isotropic guess (friction opposing the free slip): Newton's iteration first, then
  // the scans; finer scans find a root next to a pole of P_n(θ), where a coarse interval has
  // one end that does not press the contact.
  const Vec2 uft(p.u_free.y(), p.u_free.z());
  const double theta0 = uft.squaredNorm() > 0 ? std::atan2(-uft.y(), -uft.x()) : 0.0;
  if (newton_sliding(p, theta0, out)) return true;
  for (int n = kScan; n <= 64 * kScan * 16; n *= 16)
    if (scan_sliding(p, theta0, n, out)) return true;
  return false;
}

}  // namespace

LocalSolution3 solve_local_contact(const LocalProblem3& p) {
  LocalSolution3 out;
  if (p.w_inv && separate_or_stick(p.u_free, p.u_target, p.mu, *p.w_inv, out)) return out;
  if (p.u_free.x() >= p.u_target) return out;  // separation
  const Vec3 rhs(p.u_target - p.u_free.x(), -p.u_free.y(), -p.u_free.z());
  const Vec3 stick = p.w_inv ? Vec3(*p.w_inv * rhs) : Vec3(p.W.ldlt().solve(rhs));  // (w_inv: not
                                                                                   // in the cone)
  const double lim = p.mu * stick.x();
  if (stick.x() >= 0.0 && stick.y() * stick.y() + stick.z() * stick.z() <= lim * lim) {
    out.P = stick;
    out.regime = LocalRegime::sticking;
    return out;
  }
  if (p.mu > 0.0 && try_sliding(p, out)) return out;
  // Frictionless: the normal impulse alone (with friction and no admissible sliding direction,
  // not seen in the tests, the start of the last resort below).
  out.P = Vec3(std::max(0.0, (p.u_target - p.u_free.x()) / p.W(0, 0)), 0.0, 0.0);
  out.regime = out.P.x() > 0 ? LocalRegime::sliding : LocalRegime::separating;
  if (p.mu > 0.0 && out.P.x() > 0) {
    // a last resort: the projected fixed point in the W-metric's diagonal
    Vec3 P = out.P;
    for (int it = 0; it < 200; ++it) {
      const Vec3 U = p.u_free + p.W * P;
      P.x() = std::max(0.0, P.x() + (p.u_target - U.x()) / p.W(0, 0));
      Vec2 pt(P.y() - U.y() / p.W(1, 1), P.z() - U.z() / p.W(2, 2));
      const double l = p.mu * P.x();
      if (pt.squaredNorm() > l * l) pt *= l / pt.norm();
      P.y() = pt.x();
      P.z() = pt.y();
    }
    out.P = P;
    out.exact = false;
  }
  return out;
}

double local_law_residual(const LocalProblem3& p, const Vec3& P) {
  const Vec3 U = p.u_free + p.W * P;
  const double scale = 1.0 / p.W.trace();              // impulses to velocities
  double r = std::max(0.0, -P.x()) / scale;            // P_n >= 0
  r = std::max(r, std::max(0.0, p.u_target - U.x()));  // U_n >= u*
  r = std::max(r,
               std::min(std::abs(P.x()) / scale, std::abs(U.x() - p.u_target)));  // complementarity
  const Vec2 pt(P.y(), P.z()), ut(U.y(), U.z());
  const double lim = p.mu * std::max(0.0, P.x());
  r = std::max(r, std::max(0.0, pt.norm() - lim) / scale);  // in the cone
  if (pt.norm() < lim * (1 - 1e-9)) {
    r = std::max(r, ut.norm());  // inside the cone: sticking
  } else if (pt.norm() > 0) {
    const Vec2 c = pt / pt.norm();
    r = std::max(r, std::abs(ut.x() * c.y() - ut.y() * c.x()));  // slip along -P_t
    r = std::max(r, std::max(0.0, ut.dot(c)));                   // and against it
  }
  return r;
}

}  // namespace sortflow::nscd
