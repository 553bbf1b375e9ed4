#include "contact_nscd/kinematic_driver.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sortflow::nscd {

OscillationDriver::OscillationDriver(double frequency, double amplitude, const Vec3& direction,
                                     double phase)
    : f_(frequency), a_(amplitude), phase_(phase), e_(direction.normalized()) {}

void OscillationDriver::set_corner_amplitudes(const Vec3& origin, const Vec3& e1, double l1,
                                              const Vec3& e2, double l2,
                                              const std::array<double, 4>& a) {
  corners_ = true;
  o_ = origin;
  e1_ = e1.normalized();
  e2_ = e2.normalized();
  l1_ = l1;
  l2_ = l2;
  ac_ = a;
}

double OscillationDriver::amplitude(const Vec3& p0) const {
  if (!corners_) return a_;
  double s = std::clamp((p0 - o_).dot(e1_) / l1_, 0.0, 1.0);
  double u = std::clamp((p0 - o_).dot(e2_) / l2_, 0.0, 1.0);
  return (1 - s) * (1 - u) * ac_[0] + s * (1 - u) * ac_[1] + (1 - s) * u * ac_[2] + s * u * ac_[3];
}

Vec3 OscillationDriver::displacement(const Vec3& p0, double t) const {
  return amplitude(p0) * std::sin(2.0 * std::numbers::pi * f_ * t + phase_) * e_;
}

Vec3 TranslationDriver::displacement(const Vec3&, double t) const {
  return v_ * (std::clamp(t, t0_, t1_) - t0_);
}

}  // namespace sortflow::nscd
