#include "cases/common/run_output.h"

#include <cstdio>

#include "contact_nscd/start_check.h"
#include "core/case_mesh.h"

namespace sortflow::cases {

namespace {

/// n vectors as 3 n doubles, item-major.
std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out(3 * v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) out[3 * i + k] = v[i][k];
  return out;
}

template <class T>
std::vector<double> as_doubles(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}

const char* kForceSuffix[] = {"_Fx", "_Fy", "_Fz"};

}  // namespace

GrainFieldWriter::GrainFieldWriter(const std::filesystem::path& dir, const std::string& basename)
    : dir_(dir), out_(dir, basename) {}

GrainFieldWriter::GrainFieldWriter(const std::filesystem::path& dir, const CheckpointReader* ck,
                                   const std::string& prefix)
    : dir_(dir), out_(ck ? XdmfPointWriter(dir, "grains", *ck, prefix + "points/") : XdmfPointWriter(dir, "grains")) {
  if (ck && ck->get<bool>(prefix + "has_members"))
    members_ = std::make_unique<XdmfPointWriter>(dir, "members", *ck, prefix + "members/");
}

void GrainFieldWriter::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  out_.save_state(ck, prefix + "points/");
  ck.put(prefix + "has_members", members_ != nullptr);
  if (members_) members_->save_state(ck, prefix + "members/");
}

void GrainFieldWriter::write(const nscd::GrainSystem& sys, double t) {
  const nscd::Grains& g = sys.grains();
  const std::vector<double> v = flatten(g.v), w = flatten(g.w), r = as_doubles(g.radius),
                            mat = as_doubles(g.material), id = as_doubles(g.id), shape = as_doubles(g.shape);
  std::vector<double> q(4 * g.size());
  for (Index i = 0; i < g.size(); ++i) {
    q[4 * i] = g.q[i].w();
    q[4 * i + 1] = g.q[i].x();
    q[4 * i + 2] = g.q[i].y();
    q[4 * i + 3] = g.q[i].z();
  }
  out_.write(t, g.x,
             {{"velocity", 3, v.data()},
              {"angular_velocity", 3, w.data()},
              {"radius", 1, r.data()},
              {"material", 1, mat.data()},
              {"id", 1, id.data()},
              {"orientation", 4, q.data()},
              {"shape", 1, shape.data()}});
  if (!sys.has_clusters()) return;
  if (!members_) members_ = std::make_unique<XdmfPointWriter>(dir_, "members");
  std::vector<Vec3> mx;
  std::vector<double> mr;
  std::vector<Index> body;
  sys.member_spheres(mx, mr, body);
  std::vector<double> bid(body.size()), bmat(body.size());
  for (std::size_t k = 0; k < body.size(); ++k) {
    bid[k] = static_cast<double>(g.id[body[k]]);
    bmat[k] = g.material[body[k]];
  }
  members_->write(t, mx, {{"radius", 1, mr.data()}, {"id", 1, bid.data()}, {"material", 1, bmat.data()}});
}

FluidFieldWriter::FluidFieldWriter(const std::filesystem::path& dir, const Mesh& mesh) : out_(dir, "fluid", mesh) {}

FluidFieldWriter::FluidFieldWriter(const std::filesystem::path& dir, const Mesh& mesh, const CheckpointReader* ck,
                                   const std::string& prefix)
    : out_(ck ? XdmfFieldWriter(dir, "fluid", mesh, *ck, prefix) : XdmfFieldWriter(dir, "fluid", mesh)) {}

void FluidFieldWriter::write(const fluid::FluidSolver& f, const std::vector<double>& porosity, double t,
                             const std::vector<FieldView>& extra) {
  const std::vector<double> u = flatten(f.velocities());
  const std::vector<double> p = f.pressures();
  std::vector<FieldView> fields{{"velocity", 3, u.data()}, {"pressure", 1, p.data()}, {"porosity", 1, porosity.data()}};
  // RANS: the eddy viscosity too (zero until the closure has set it)
  std::vector<double> nu_t;
  if (f.problem().turbulence != fluid::Turbulence::none) {
    nu_t = f.eddy_viscosity();
    if (nu_t.empty()) nu_t.assign(p.size(), 0.0);
    fields.push_back({"eddy_viscosity", 1, nu_t.data()});
  }
  fields.insert(fields.end(), extra.begin(), extra.end());
  out_.write(t, fields);
}

ProbeWriter::ProbeWriter(const std::filesystem::path& dir, const Mesh& mesh, std::vector<fluid::Probe> probes,
                         bool even_if_none)
    : probes_(mesh, std::move(probes)) {
  if (probes_.size() > 0 || even_if_none) csv_ = std::make_unique<CsvWriter>(dir / "probes.csv", probes_.columns(mesh.dim()));
}

ProbeWriter::ProbeWriter(const std::filesystem::path& dir, const Mesh& mesh, std::vector<fluid::Probe> probes,
                         bool even_if_none, const CheckpointReader* ck, const std::string& prefix)
    : probes_(mesh, std::move(probes)) {
  if (probes_.size() > 0 || even_if_none) csv_ = csv_writer(dir / "probes.csv", probes_.columns(mesh.dim()), ck, prefix);
}

void ProbeWriter::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  if (csv_) csv_->save_state(ck, prefix);
}

std::unique_ptr<CsvWriter> csv_writer(const std::filesystem::path& path, const std::vector<std::string>& columns,
                                      const CheckpointReader* ck, const std::string& prefix) {
  return ck ? std::make_unique<CsvWriter>(path, columns, *ck, prefix) : std::make_unique<CsvWriter>(path, columns);
}

CheckpointWriter begin_checkpoint(const Case& c, const RunContext& ctx, long step, const OutputClock& clock) {
  CheckpointWriter w;
  w.put(kCheckpointCase, c.resolved_toml());
  w.put(kCheckpointSmoke, ctx.smoke);
  w.put("run/step", step);
  clock.save_state(w, "run/clock/");
  return w;
}

long first_step(const CheckpointReader* ck) { return ck ? ck->get<long>("run/step") + 1 : 1; }

OutputClock output_clock(const Case& c, const CheckpointReader* ck) {
  return ck ? OutputClock(c.real("output.interval"), *ck, "run/clock/") : OutputClock(c.real("output.interval"));
}

std::unique_ptr<CheckpointReader> restart_checkpoint(const RunContext& ctx) {
  if (ctx.restart.empty()) return nullptr;
  return std::make_unique<CheckpointReader>(ctx.restart);
}

void ProbeWriter::write(const fluid::FluidSolver& fluid, double t) {
  if (csv_) csv_->row(probes_.row(fluid, t));
}

std::vector<std::string> boundary_columns(const fluid::FluidProblem& problem, int dim) {
  std::vector<std::string> cols;
  for (const auto& b : problem.boundaries) {
    cols.push_back(b.group + "_flux");
    for (int k = 0; k < dim; ++k) cols.push_back(b.group + kForceSuffix[k]);
  }
  return cols;
}

void append_boundary_values(std::vector<double>& row, const std::vector<fluid::BoundaryFlux>& fluxes, int dim) {
  for (const auto& b : fluxes) {
    row.push_back(b.flux);
    for (int k = 0; k < dim; ++k) row.push_back(b.force[k]);
  }
}

std::vector<std::string> obstacle_force_columns(const nscd::GrainSystem& sys) {
  std::vector<std::string> cols;
  for (int g = 0; g < sys.obstacles().n_groups(); ++g)
    for (int k = 0; k < sys.dim(); ++k) cols.push_back(sys.obstacles().group(g).name + kForceSuffix[k]);
  return cols;
}

void append_obstacle_forces(std::vector<double>& row, const nscd::StepDiagnostics& d, int dim) {
  for (const Vec3& f : d.group_force)
    for (int k = 0; k < dim; ++k) row.push_back(f[k]);
}

long report_contact_warnings(const nscd::StepDiagnostics& d, long step, double t) {
  if (d.n_warnings > 0)
    std::fprintf(stderr,
                 "\nwarning: step %ld, t = %.4f s: contact solve out of budget in %d sub-step(s) "
                 "(max interpenetration %.3g m)\n",
                 step, t, d.n_warnings, d.max_interpenetration);
  return d.n_warnings;
}

int warn_start_placement(const nscd::GrainSystem& sys) {
  const auto lines = nscd::describe(nscd::start_placement(sys, sys.settings().tol));
  for (const auto& l : lines) std::fprintf(stderr, "warning: %s\n", l.c_str());
  return static_cast<int>(lines.size());
}

Mesh timed_case_mesh(const Case& c, bool smoke, PhaseTimers& timers) {
  auto _ = timers.scope("mesh");
  return load_mesh(mesh_source_from_case(c, smoke));
}

int log_every(const Case& c, const RunContext& ctx) {
  return ctx.log_every > 0 ? ctx.log_every : static_cast<int>(c.integer("output.log_every"));
}

}  // namespace sortflow::cases
