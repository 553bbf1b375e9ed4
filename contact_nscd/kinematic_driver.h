// Kinematic drivers of obstacle groups (docs/MODEL.md §2: a belt, a vibrating feeder, a
// lifted container): prescribed motions that no contact force can change. Case files choose
// them by name through kinematic_drivers() (grain_scene.h).
//
// A driver gives, for a material point of the obstacle whose rest position is p0:
//   d(p0, t)   its displacement (m): the geometry moves (vibrating plate, lifted container);
//   v_s(p0, t) a surface velocity (m/s) that does not move the geometry (conveyor belt).
// The velocity of the obstacle point seen by a contact over a step [t, t+h] is
//   u_b = (d(p0, t+h) - d(p0, t)) / h + (v_s - (v_s.n) n)
// (the exact mean velocity over the step, so gaps stay consistent with the moved geometry;
// only the tangential part of v_s acts).
//
//   SurfaceVelocityDriver  v_s = velocity (m/s, any)                        ("belt")
//   OscillationDriver      d = A(p0) sin(2 pi f t + phase) e,  f (Hz, > 0), e unit direction,
//                          A (m, >= 0) uniform or bilinear between four plate corners
//                          (frame origin o, unit axes e1, e2, lengths L1, L2; corner
//                          amplitudes A00, A10, A01, A11 at (0,0), (L1,0), (0,L2), (L1,L2))
//                                                                            ("oscillation")
//   TranslationDriver      d = V (clamp(t, t0, t1) - t0),  V (m/s), t0 <= t1 (s) ("translation")
//   RotationDriver         v_s = omega x (p0 - c),  omega (rad/s, any), c (m) a point of the
//                          axis: a turning surface whose geometry stays (a head pulley)
//                                                                            ("rotation")
#pragma once

#include <array>
#include <memory>

#include "core/types.h"

namespace sortflow::nscd {

class KinematicDriver {
 public:
  virtual ~KinematicDriver() = default;
  virtual Vec3 displacement(const Vec3& p0, double t) const { return Vec3::Zero(); }
  virtual Vec3 surface_velocity(const Vec3& p0, double t) const { return Vec3::Zero(); }
  /// True if displacement() is not identically zero (the geometry must be updated).
  virtual bool moves_geometry() const { return false; }
};

class SurfaceVelocityDriver : public KinematicDriver {
 public:
  explicit SurfaceVelocityDriver(const Vec3& velocity) : v_(velocity) {}
  Vec3 surface_velocity(const Vec3&, double) const override { return v_; }

 private:
  Vec3 v_;
};

class OscillationDriver : public KinematicDriver {
 public:
  /// Uniform amplitude.
  OscillationDriver(double frequency, double amplitude, const Vec3& direction, double phase = 0.0);
  /// Amplitudes per plate corner, interpolated bilinearly (clamped outside the plate).
  void set_corner_amplitudes(const Vec3& origin, const Vec3& e1, double l1, const Vec3& e2,
                             double l2, const std::array<double, 4>& a00_a10_a01_a11);
  double amplitude(const Vec3& p0) const;
  Vec3 displacement(const Vec3& p0, double t) const override;
  bool moves_geometry() const override { return true; }

 private:
  double f_, a_, phase_;
  Vec3 e_;
  bool corners_ = false;
  Vec3 o_, e1_, e2_;
  double l1_ = 1, l2_ = 1;
  std::array<double, 4> ac_{};
};

class TranslationDriver : public KinematicDriver {
 public:
  TranslationDriver(const Vec3& velocity, double t_start, double t_end)
      : v_(velocity), t0_(t_start), t1_(t_end) {}
  Vec3 displacement(const Vec3&, double t) const override;
  bool moves_geometry() const override { return true; }

 private:
  Vec3 v_;
  double t0_, t1_;
};

class RotationDriver : public KinematicDriver {
 public:
  RotationDriver(const Vec3& omega, const Vec3& centre) : w_(omega), c_(centre) {}
  Vec3 surface_velocity(const Vec3& p0, double) const override { return w_.cross(p0 - c_); }

 private:
  Vec3 w_, c_;
};

}  // namespace sortflow::nscd
