// One-way coupling (docs/MODEL.md §3.5, last paragraph; issue 5 item 6): a fluid velocity field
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
// the valve bar), copy k occupying {x : x − o_k ∈ mesh}. A copy is switched on by its
// schedule, by the caller, or both:
//     scheduled(k, t)  add_copy(o) (empty schedule): always; add_copy(o, intervals): t in one
//                      of the intervals [t_on, t_off) (s); add_switched_copy(o): never;
//     switched(k)      set by the caller between steps with switch_copy(k, on) (the valve
//                      bar opening and closing its valves while a run goes); initially off
//                      (add_switched_copy(o, true): on);
//     active(k, t) = switched(k) OR scheduled(k, t).
// So a valve driven at run time is a switched copy; switching a scheduled copy on holds it on
// outside its intervals, switching it off returns it to its schedule (it cannot cut a
// scheduled interval short). At a point x and time t the sampled velocity is, over the active
// copies that contain x,
//     u(x, t) = u_k*(x − o_k*),   k* = argmax_k |u_k(x − o_k)|    (the larger magnitude wins,
//                                                                  the lowest k on a tie),
// and 0 (fluid at rest) where no active copy contains x. Without add_copy() or
// add_switched_copy() the field is one copy at offset 0, always on.
//
// Jet copies (issue 18 item 4): a field exported by a fluid run with a [jet]
// (cases/fluid/jet_export.h) carries its nozzle's frame (JetFrame: the exit centre o_f and the
// unit axis a_f in the field's coordinates, whether the field is axisymmetric or 3D, the exit
// d and U the fluid imposed, the air ρ and μ), stored as attributes of the group /jet of the
// HDF5 file. A jet copy k places that nozzle at o_k with the unit axis a_k in 3D (add_copy(o,
// a, schedule), add_switched_copy(o, a, on); the same schedules, switches and overlap rule):
//   axisymmetric field (2D mesh in the x–r half-plane, x the axis, y = r ≥ 0, a_f = +x, o_f on
//   the axis): a point x maps to
//       s = (x − o_k)·a_k,  ρ = |(x − o_k) − s a_k|,  field point o_f + (s, ρ, 0),
//   and the field's (u_x, u_y) = (u_s, u_r) back to u = u_s a_k + u_r e_r, e_r = ((x − o_k) −
//   s a_k)/ρ (on the axis, ρ = 0: u = u_s a_k; the swirl component u_z is dropped);
//   3D field: R_k, the smallest rotation taking a_f to a_k (about a_f × a_k; the roll about
//   the axis is left as exported), maps x to o_f + R_kᵀ(x − o_k) and u back to R_k u.
// |u| is unchanged by either map, so the larger-magnitude rule compares the same norms. A
// field's copies are all translations or all jets (mixing them throws std::logic_error); jet
// copies need the frame (from load() or set_jet_frame()).
//
// Location of a point in the copies near it only: the field mesh's box, widened by
// m = 1e-6 × its largest extent, is each copy's box B (shifted by o_k); the point locator
// attributes a point to a cell only within its tolerance 1e-10 (barycentric) of the mesh, well
// inside m, so a copy whose box does not hold x cannot contain it. A bin index of the copies
// along the bar's axis (the axis of largest spread of the offsets, bins about one box wide)
// lists the copies whose box may hold x; each is tested (x − o_k ∈ B; x, y only in 2D, as the
// locator) before the locator is called. A jet copy's box is the world box of its region (the
// cylinder s ∈ B_x − o_f,x, ρ ≤ B_y,hi of an axisymmetric field; the rotated corners of B for
// a 3D one), widened by a rounding slack, so a point outside it maps outside B; its bins are
// along the world axis (of three) of largest spread of the origins. A point then costs O(copies
// near it), and the sample is bit for bit the one of locating x in every active copy in index
// order.
//
// OneWayCoupling: advances a GrainSystem in a OneWayField. Per grain p, over a step Δt at
// time t (the field sampled at t + Δt, the end of the step):
//     F_b = −ρ Vₚ g                         (buoyancy: the field's pressure is taken hydrostatic)
//     ṽₚ = vₚ + Δt (g + F_b/mₚ),  w̃ = u(xₚ, t + Δt) − ṽₚ,
//     γ̃ = γ/(1 + γ Δt/mₚ),  γ = C_d·law(|w̃|/(1 + γΔt/mₚ), φ = 1, dₚ, φ_s, φ_⊥)
//                                      (fixed point, 5 passes: ImplicitDrag, implicit_drag.h,
//                                       the component CoupledSolver uses; docs/MODEL.md §3.3)
//     force = mₚ g + F_b + γ̃ w̃,  held fixed over the NSCD sub-steps (GrainSystem::step).
// The shapes (φ_s, φ_⊥ per material, OneWaySettings::shapes) reach the drag law as in the
// two-way coupling. 2D: as CoupledSolver, the sphere coefficient is scaled by
// (π r²)/(4/3 π r³). A caller switches copies (OneWayField::switch_copy) between steps; the
// field must outlive the coupling, which refers to it.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"
#include "core/mesh.h"
#include "core/point_locator.h"
#include "core/progress.h"
#include "coupling/drag_law.h"
#include "coupling/implicit_drag.h"

namespace sortflow::coupling {

/// An on-interval [t_on, t_off) of a copy, s.
struct Interval {
  double on = 0.0, off = 0.0;
};

/// A jet field's nozzle, in the field's own coordinates (see the header comment).
struct JetFrame {
  bool axisymmetric = true;      ///< a 2D x–r field (x the axis, y = r); false: a 3D field
  Vec3 origin = Vec3::Zero();    ///< o_f, the centre of the exit the fluid imposed, m
  Vec3 axis = Vec3::UnitX();     ///< a_f, the unit jet direction
  double exit_diameter = 0.0;    ///< d of the imposed exit (the notional nozzle's d_eq), m
  double nozzle_diameter = 0.0;  ///< d_e, the real nozzle's exit diameter, m
  double exit_velocity = 0.0;    ///< U of the imposed exit (U_eq), m/s
  double density = 0.0;          ///< the air's ρ, kg/m³
  double viscosity = 0.0;        ///< the air's μ, Pa s
};

/// Write `frame` as the attributes of the group /jet of an existing HDF5 file (replacing a
/// previous /jet); throws RunError if the file cannot be written.
void write_jet_frame(const std::filesystem::path& h5, const JetFrame& frame);
/// The frame in /jet of an HDF5 file, or none if it has no /jet; throws InputError naming the
/// file and the attribute if one is missing or malformed.
std::optional<JetFrame> read_jet_frame(const std::filesystem::path& h5);

class OneWayField {
 public:
  /// A field from nodal values (velocity: n_nodes vectors, m/s).
  OneWayField(Mesh mesh, std::vector<Vec3> velocity);
  /// Load from an XdmfFieldWriter HDF5 file; step < 0: the last step. Throws InputError
  /// naming the file and the dataset if it cannot be read.
  static OneWayField load(const std::filesystem::path& h5, int step = -1,
                          const std::string& dataset = "velocity");
  /// load() also reads the file's /jet frame (read_jet_frame) when it has one.

  /// Give the field its nozzle's frame (before any jet copy; std::invalid_argument if it does
  /// not fit the mesh: axisymmetric needs a 2D mesh, a_f = +x and o_f on the axis, y = 0; 3D a
  /// 3D mesh and a non-zero axis, normalised here).
  void set_jet_frame(JetFrame frame);
  const std::optional<JetFrame>& jet_frame() const { return frame_; }

  OneWayField(OneWayField&&) noexcept;
  OneWayField& operator=(OneWayField&&) = delete;
  ~OneWayField();

  /// Add a copy translated by `offset` (m), on during the intervals of `schedule`
  /// (empty: always on); returns its index. Intervals need on <= off (std::invalid_argument).
  int add_copy(const Vec3& offset, std::vector<Interval> schedule = {});
  /// Add a copy translated by `offset` (m) that only the caller switches (switch_copy);
  /// `on`: its initial state. Returns its index.
  int add_switched_copy(const Vec3& offset, bool on = false);
  /// Add a jet copy: the nozzle at `origin` (m) blowing along `axis` (any non-zero length),
  /// on during the intervals of `schedule` (empty: always on); returns its index. Needs the
  /// jet frame (std::logic_error), a non-zero axis (std::invalid_argument).
  template <class Axis>
  int add_copy(const Vec3& origin, const Eigen::MatrixBase<Axis>& axis,
               std::vector<Interval> schedule = {}) {
    return add_jet_copy(origin, Vec3(axis), std::move(schedule), false, false);
  }
  /// Add a jet copy that only the caller switches (switch_copy); `on`: its initial state.
  template <class Axis>
  int add_switched_copy(const Vec3& origin, const Eigen::MatrixBase<Axis>& axis, bool on = false) {
    return add_jet_copy(origin, Vec3(axis), {}, true, on);
  }
  /// The caller's switch of a copy, set between steps: active(copy, t) = on OR scheduled.
  /// Throws std::out_of_range for a copy index outside [0, n_copies()).
  void switch_copy(int copy, bool on);
  bool switched_on(int copy) const { return copies_.at(copy).switched; }
  int n_copies() const { return static_cast<int>(copies_.size()); }
  /// A translation copy's offset, a jet copy's nozzle origin (m).
  const Vec3& offset(int copy) const { return copies_.at(copy).offset; }
  bool is_jet(int copy) const { return copies_.at(copy).jet; }
  /// A jet copy's unit axis.
  const Vec3& axis(int copy) const { return copies_.at(copy).axis; }
  /// Whether a copy is on at time t (s): switched on, or scheduled at t.
  bool active(int copy, double t) const;
  /// The velocity at x and time t (the overlap rule above).
  Vec3 sample(const Vec3& x, double t) const;
  /// The velocity of copy k alone at x (zero outside it), ignoring the schedule and the switch.
  Vec3 sample_copy(int copy, const Vec3& x) const;

  const Mesh& mesh() const { return *mesh_; }
  const std::vector<Vec3>& velocity() const { return velocity_; }

 private:
  struct Copy {
    Vec3 offset;
    std::vector<Interval> schedule;
    bool always = false;    ///< scheduled at all times (add_copy with an empty schedule)
    bool switched = false;  ///< the caller's switch
    bool jet = false;       ///< a jet copy: offset is the origin o_k
    Vec3 axis = Vec3::UnitX();         ///< a_k (jet copies)
    Mat3 rotation = Mat3::Identity();  ///< R_k (jet copies of a 3D field)
    Vec3 world_lo = Vec3::Zero(), world_hi = Vec3::Zero();  ///< the world box (jet copies)
  };
  /// The copies whose box may hold a point, by bins along one axis (CSR, copies in
  /// increasing index order in each bin).
  struct CopyBins {
    int axis = 0;
    double lo = 0.0, inv_width = 0.0;
    int n_bins = 1;
    std::vector<int> offsets{0, 0}, copies;
  };
  int add_jet_copy(const Vec3& origin, const Vec3& axis, std::vector<Interval> schedule,
                   bool switched_only, bool on);
  void set_world_box(Copy& c) const;
  /// The field point of jet copy k for a world point x, and e_r (axisymmetric; zero on the axis).
  Vec3 field_point(const Copy& c, const Vec3& x, Vec3& e_r) const;
  int push_copy(Copy c);
  void index_copies();
  bool in_box(int copy, const Vec3& x) const;
  /// u of copy k at x: P1 at x − o_k if the locator finds it in the mesh, else 0.
  Vec3 interpolate(int copy, const Vec3& x) const;

  std::unique_ptr<Mesh> mesh_;  ///< owned on the heap so the locator's reference survives moves
  std::vector<Vec3> velocity_;
  std::unique_ptr<PointLocator> locator_;
  std::vector<Copy> copies_;
  bool explicit_copies_ = false;
  std::optional<JetFrame> frame_;
  Vec3 box_lo_, box_hi_;  ///< the mesh's box widened by m: the box of a copy at offset 0
  CopyBins bins_;
};

struct OneWaySettings {
  std::string drag_law = "dallavalle";
  DragParameters drag;         ///< C_d multiplier, β
  double density = 1.225;      ///< fluid ρ, kg/m³ (air by default)
  double viscosity = 1.79e-5;  ///< fluid μ, Pa s
  Vec3 gravity = Vec3(0, -9.81, 0);
  bool buoyancy = true;  ///< add −ρ V g
  /// Shape per material index (φ_s, φ_⊥) for the drag law; materials beyond it: spheres.
  std::vector<GrainShape> shapes;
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
  /// The implicit drag (law, ρ, μ, dimension, shapes) of this coupling.
  const ImplicitDrag& drag() const { return implicit_drag_; }

 private:
  const OneWayField& field_;
  nscd::GrainSystem& grains_;
  OneWaySettings settings_;
  PhaseTimers* timers_;
  PhaseTimers own_timers_;
  ImplicitDrag implicit_drag_;
  std::vector<Vec3> drag_;
  double time_ = 0.0;
  long n_steps_ = 0;
};

}  // namespace sortflow::coupling
