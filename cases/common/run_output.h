// What every runner writes, written in one place (the runners live in cases/<kind>/):
//
//   GrainFieldWriter  <dir>/grains.h5 + grains.xdmf: the grains as a ParaView point cloud
//                     (position; velocity and angular_velocity m/s and rad/s; radius m, a
//                     cluster's bounding radius; material index; id; orientation, the unit
//                     quaternion (w, x, y, z) body -> world; shape, -1 for a sphere), one
//                     output per call; with clusters also <dir>/members.h5 + members.xdmf, every
//                     member sphere (radius, body id, material) so ParaView shows the shapes;
//   FluidFieldWriter  <dir>/fluid.h5 + fluid.xdmf: nodal velocity (superficial, m/s),
//                     pressure (Pa) and porosity on the mesh, and with a turbulence closure
//                     (fluid.turbulence != none) the eddy viscosity nu_T (m²/s);
//   ProbeWriter       <dir>/probes.csv: u, p, φ at the case's [[probes]] every step;
//   boundary_columns / append_boundary_values: per fluid boundary group the flux ∫u·n dΓ
//                     (m³/s) and the force (N) as CSV columns <group>_flux, <group>_Fx ...
//   report_contact_warnings: a contact solve out of budget, on stderr with step and time.
// All writers write on the calling rank; runners create them on rank 0 only.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"
#include "core/case_file.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/runner.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/probes.h"

namespace sortflow::cases {

class GrainFieldWriter {
 public:
  explicit GrainFieldWriter(const std::filesystem::path& dir, const std::string& basename = "grains");
  /// A restart: continues the series saved under `prefix` (ck null: a new series).
  GrainFieldWriter(const std::filesystem::path& dir, const CheckpointReader* ck, const std::string& prefix);
  void write(const nscd::GrainSystem& grains, double t);
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;

 private:
  std::filesystem::path dir_;
  XdmfPointWriter out_;
  std::unique_ptr<XdmfPointWriter> members_;
};

class FluidFieldWriter {
 public:
  FluidFieldWriter(const std::filesystem::path& dir, const Mesh& mesh);
  /// A restart: continues the series saved under `prefix` (ck null: a new series).
  FluidFieldWriter(const std::filesystem::path& dir, const Mesh& mesh, const CheckpointReader* ck,
                   const std::string& prefix);
  void save_state(CheckpointWriter& ck, const std::string& prefix) const { out_.save_state(ck, prefix); }
  /// `porosity`: one value per node (the coupled runners' φ, the fluid's own otherwise);
  /// `extra`: more nodal fields (the k–ε model's k and ε), written after the fluid's own.
  void write(const fluid::FluidSolver& fluid, const std::vector<double>& porosity, double t,
             const std::vector<FieldView>& extra = {});

 private:
  XdmfFieldWriter out_;
};

class ProbeWriter {
 public:
  /// Locates the probes (InputError naming a probe outside the mesh); without probes no
  /// file unless `even_if_none` (then a file of times only).
  ProbeWriter(const std::filesystem::path& dir, const Mesh& mesh, std::vector<fluid::Probe> probes,
              bool even_if_none = false);
  /// A restart: probes.csv cut back to its size saved under `prefix` (ck null: a new file).
  ProbeWriter(const std::filesystem::path& dir, const Mesh& mesh, std::vector<fluid::Probe> probes, bool even_if_none,
              const CheckpointReader* ck, const std::string& prefix);
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void write(const fluid::FluidSolver& fluid, double t);
  std::size_t size() const { return probes_.size(); }

 private:
  fluid::ProbeSet probes_;
  std::unique_ptr<CsvWriter> csv_;
};

/// A CSV writer, new or (ck not null) continuing the file saved under `prefix`.
std::unique_ptr<CsvWriter> csv_writer(const std::filesystem::path& path, const std::vector<std::string>& columns,
                                      const CheckpointReader* ck, const std::string& prefix);

/// A runner's checkpoint of step `step`, begun: the resolved case and the run mode (--smoke),
/// which `sortflow run --restart` checks against the case it is given (core/checkpoint.h),
/// the step ("run/step") and the output clock ("run/clock/").
CheckpointWriter begin_checkpoint(const Case& c, const RunContext& ctx, long step, const OutputClock& clock);
/// The checkpoint a run continues from (RunContext::restart), or null for a new run.
std::unique_ptr<CheckpointReader> restart_checkpoint(const RunContext& ctx);
/// The time loop's first step: 1, or the one after the checkpoint's.
long first_step(const CheckpointReader* ck);
/// The clock of the field outputs (output.interval): new, or continuing the checkpoint's.
OutputClock output_clock(const Case& c, const CheckpointReader* ck);

/// Columns <group>_flux, <group>_Fx, _Fy[, _Fz] for every boundary of the fluid problem.
std::vector<std::string> boundary_columns(const fluid::FluidProblem& problem, int dim);
/// Appends the values of boundary_columns() (fluxes from FluidSolver::boundary_fluxes()).
void append_boundary_values(std::vector<double>& row, const std::vector<fluid::BoundaryFlux>& fluxes, int dim);

/// Columns <group>_Fx, _Fy[, _Fz]: the mean contact force on each obstacle group.
std::vector<std::string> obstacle_force_columns(const nscd::GrainSystem& grains);
void append_obstacle_forces(std::vector<double>& row, const nscd::StepDiagnostics& d, int dim);

/// Prints a warning for a contact solve accepted out of budget; returns the count.
long report_contact_warnings(const nscd::StepDiagnostics& d, long step, double t);

/// Before the run, on stderr: grains that start behind a plane or overlapping an obstacle by
/// more than the contact tolerance (contact_nscd/start_check.h); returns how many lines.
int warn_start_placement(const nscd::GrainSystem& sys);

/// The case's mesh (mesh_source_from_case), timed as the phase "mesh".
Mesh timed_case_mesh(const Case& c, bool smoke, PhaseTimers& timers);

/// Steps between two progress lines (the command line's --log-every, else output.log_every).
int log_every(const Case& c, const RunContext& ctx);

}  // namespace sortflow::cases
