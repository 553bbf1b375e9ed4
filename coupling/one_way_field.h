// One-way coupling (MODEL.md §3.5, last paragraph; issue 5 item 6): a fluid velocity field
// that the grains feel but do not change — the optical sorter's air jets.
//
// OneWayField: a P1 velocity field u(x) on a simplex mesh, loaded from an HDF5 file written
// by XdmfFieldWriter (core/output.h): /mesh/geometry (n_nodes × 3, double), /mesh/topology
// (n_cells × (d+1), int32, 0-based), /step_NNNNNN/<dataset> (n_nodes × 3, double; default
// dataset "velocity", default step the last one). The field is the fluid velocity the grains
// see (m/s); a field computed by fluid_fem without grains has φ ≡ 1, so its superficial
// velocity is the intrinsic one.
//
// Copies: the field may be replicated by translation (the copies of one nozzle's jet along
// the valve bar), copy k occupying {x : x − o_k ∈ mesh}, each switched on by a schedule, a
// list of intervals [t_on, t_off) (s; an empty schedule means always on). At a point x and
// time t the sampled velocity is, over the active copies that contain x,
//     u(x, t) = u_k*(x − o_k*),   k* = argmax_k |u_k(x − o_k)|    (the larger magnitude wins),
// and 0 (fluid at rest) where no active copy contains x. Without add_copy() the field is one
// copy at offset 0, always on.
//
// OneWayCoupling: advances a GrainSystem in a OneWayField. Per grain p, over a step Δt at
// time t (the field sampled at t + Δt, the end of the step):
//     F_b = −ρ Vₚ g                         (buoyancy: the field's pressure is taken hydrostatic)
//     ṽₚ = vₚ + Δt (g + F_b/mₚ),  w̃ = u(xₚ, t + Δt) − ṽₚ,
//     γ̃ = γ/(1 + γ Δt/mₚ),  γ = C_d·law(|w̃|/(1 + γΔt/mₚ), φ = 1, dₚ)   (fixed point, as CoupledSolver)
//     force = mₚ g + F_b + γ̃ w̃,  held fixed over the NSCD sub-steps (GrainSystem::step).
// 2D: as CoupledSolver, the sphere coefficient is scaled by (π r²)/(4/3 π r³).
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"
#include "core/mesh.h"
#include "core/point_locator.h"
#include "core/progress.h"
#include "coupling/drag_law.h"

namespace sortflow::coupling {

/// An on-interval [t_on, t_off) of a copy, s.
struct Interval {
  double on = 0.0, off = 0.0;
};

class OneWayField {
 public:
  /// A field from nodal values (velocity: n_nodes vectors, m/s).
  OneWayField(Mesh mesh, std::vector<Vec3> velocity);
  /// Load from an XdmfFieldWriter HDF5 file; step < 0: the last step. Throws InputError
  /// naming the file and the dataset if it cannot be read.
  static OneWayField load(const std::filesystem::path& h5, int step = -1,
                          const std::string& dataset = "velocity");

  OneWayField(OneWayField&&) noexcept;
  OneWayField& operator=(OneWayField&&) = delete;
  ~OneWayField();

  /// Add a copy translated by `offset` (m), on during the intervals of `schedule`
  /// (empty: always on); returns its index. Intervals need on <= off (std::invalid_argument).
  int add_copy(const Vec3& offset, std::vector<Interval> schedule = {});
  int n_copies() const { return static_cast<int>(copies_.size()); }
  bool active(int copy, double t) const;
  /// The velocity at x and time t (the overlap rule above).
  Vec3 sample(const Vec3& x, double t) const;
  /// The velocity of copy k alone at x (zero outside it), ignoring the schedule.
  Vec3 sample_copy(int copy, const Vec3& x) const;

  const Mesh& mesh() const { return *mesh_; }
  const std::vector<Vec3>& velocity() const { return velocity_; }

 private:
  struct Copy {
    Vec3 offset;
    std::vector<Interval> schedule;
  };
  std::unique_ptr<Mesh> mesh_;  ///< owned on the heap so the locator's reference survives moves
  std::vector<Vec3> velocity_;
  std::unique_ptr<PointLocator> locator_;
  std::vector<Copy> copies_;
  bool explicit_copies_ = false;
};

struct OneWaySettings {
  std::string drag_law = "dallavalle";
  DragParameters drag;        ///< C_d multiplier, β
  double density = 1.225;     ///< fluid ρ, kg/m³ (air by default)
  double viscosity = 1.79e-5; ///< fluid μ, Pa s
  Vec3 gravity = Vec3(0, -9.81, 0);
  bool buoyancy = true;       ///< add −ρ V g
};

class OneWayCoupling {
 public:
  OneWayCoupling(const OneWayField& field, nscd::GrainSystem& grains, OneWaySettings settings,
                 PhaseTimers* timers = nullptr);
  /// One step of Δt (> 0) from time(); throws RunError on a NaN in the grains.
  nscd::StepDiagnostics step(double dt);
  double time() const { return time_; }
  void set_time(double t) { time_ = t; }
  /// Drag on each grain in the last step (N), indexed like the grains before the step.
  const std::vector<Vec3>& drag_force() const { return drag_; }

 private:
  double gamma(Index p, double slip) const;
  const OneWayField& field_;
  nscd::GrainSystem& grains_;
  OneWaySettings settings_;
  PhaseTimers* timers_;
  PhaseTimers own_timers_;
  std::unique_ptr<DragLaw> law_;
  std::vector<Vec3> drag_;
  double time_ = 0.0;
  long n_steps_ = 0;
};

}  // namespace sortflow::coupling
