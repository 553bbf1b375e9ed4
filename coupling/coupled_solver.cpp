#include "coupling/coupled_solver.h"

#include <cmath>
#include <sstream>

#include "core/input_error.h"

namespace sortflow::coupling {

namespace {

ImplicitDragSettings drag_settings(const CouplingSettings& s, const fluid::FluidSolver& fluid,
                                   int dim, std::vector<GrainShape> shapes) {
  ImplicitDragSettings d;
  d.law = s.drag_law;
  d.drag = s.drag;
  d.density = fluid.problem().properties.density;
  d.viscosity = fluid.problem().properties.viscosity;
  d.dim = dim;
  d.porosity_floor = s.porosity_floor;
  d.shapes = std::move(shapes);
  return d;
}

}  // namespace

CoupledSolver::CoupledSolver(const Mesh& mesh, fluid::FluidSolver& fluid, nscd::GrainSystem& grains,
                             CouplingSettings settings, std::vector<GrainShape> shapes,
                             PhaseTimers* timers)
    : mesh_(mesh),
      fluid_(fluid),
      grains_(grains),
      settings_(std::move(settings)),
      timers_(timers ? timers : &own_timers_),
      locator_(mesh),
      projection_(mesh, locator_, settings_.porosity_floor, settings_.sphere_equivalent),
      drag_(drag_settings(settings_, fluid, mesh.dim(), std::move(shapes))) {}

double CoupledSolver::grain_volume(Index i) const { return coupling::grain_volume(grains_, i); }

void CoupledSolver::initialize() {
  compute_porosity();
  phi_old_ = phi_;
  fluid_.set_porosity(phi_, phi_old_);
  time_ = fluid_.time();
}

void CoupledSolver::compute_porosity() {
  auto scope = timers_->scope("coupling: porosity");
  const auto& g = grains_.grains();
  projection_.locate(g.x, g.id);
  if (grains_.has_clusters()) {
    compute_cluster_porosity();
    return;
  }
  std::vector<double> vol(g.size());
  for (Index i = 0; i < g.size(); ++i) vol[i] = grain_volume(i);
  phi_ = projection_.porosity(vol);
}

void CoupledSolver::compute_cluster_porosity() {
  // Each member carries its share of the union's volume, V_k = V (r_k³ / Σ_j r_j³), at its own
  // centre: the body's volume counted once, spread where its members are.
  const auto& g = grains_.grains();
  std::vector<Vec3> mx;
  std::vector<double> mr;
  std::vector<Index> body;
  grains_.member_spheres(mx, mr, body);
  std::vector<double> sum_r3(g.size(), 0.0), vol(mx.size());
  for (std::size_t k = 0; k < mx.size(); ++k) sum_r3[body[k]] += mr[k] * mr[k] * mr[k];
  std::vector<Index> ids(mx.size());
  for (std::size_t k = 0; k < mx.size(); ++k) {
    vol[k] = grain_volume(body[k]) * mr[k] * mr[k] * mr[k] / sum_r3[body[k]];
    ids[k] = static_cast<Index>(k);
  }
  if (!members_)
    members_ = std::make_unique<PorosityProjection>(mesh_, locator_, settings_.porosity_floor,
                                                    settings_.sphere_equivalent);
  members_->locate(mx, ids);
  phi_ = members_->porosity(vol);
}

DragGrain CoupledSolver::drag_grain(Index p, double inv_mass, const Vec3& slip) const {
  return coupling::drag_grain(grains_, p, inv_mass, slip);
}

void CoupledSolver::compute_drag_field(double dt) {
  auto scope = timers_->scope("coupling: drag field");
  const auto& g = grains_.grains();
  const auto& loc = projection_.locations();
  const Index n = g.size();
  gamma_eff_.assign(n, 0.0);
  v_pred_.assign(n, Vec3::Zero());
  const bool fixed = settings_.fixed_grains;
  for (Index p = 0; p < n; ++p) {
    const double inv_mass = fixed ? 0.0 : g.inv_mass[p];  // a fixed grain: m → ∞
    v_pred_[p] = fixed ? g.v[p] : Vec3(g.v[p] + dt * settings_.gravity);
    if (!loc[p].found()) continue;
    fluid::PointSample s = fluid_.sample(loc[p].cell, loc[p].bary);
    const double V = grain_volume(p);
    v_pred_[p] += dt * (-V * s.grad_p) * inv_mass;
    const double phi = std::max(s.phi, settings_.porosity_floor);
    // γ̃ = γ/(1 + γΔt/m), γ at the end-of-step slip w̃/(1 + γΔt/m) (ImplicitDrag).
    const Vec3 w_free = s.u / phi - v_pred_[p];
    gamma_eff_[p] = drag_.coefficient(drag_grain(p, inv_mass, w_free), w_free.norm(), phi, dt);
  }
  if (!settings_.two_way) return;
  std::vector<Vec3> gv(n);
  for (Index p = 0; p < n; ++p) gv[p] = gamma_eff_[p] * v_pred_[p];
  fluid::CouplingFields fields;
  fields.porosity = phi_;
  fields.porosity_old = phi_old_;
  fields.drag_coefficient = projection_.spread(gamma_eff_);
  fields.volume_force = projection_.spread(gv);
  fluid_.set_coupling(fields);
}

void CoupledSolver::solve_fluid(double dt, CoupledReport& report) {
  if (!settings_.two_way) return;
  auto scope = timers_->scope("fluid solve");
  try {
    report.fluid = fluid_.step(dt);
  } catch (const RunError& e) {
    std::ostringstream os;
    os << "fluid step failed at step " << n_steps_ + 1 << ", t = " << time_ + dt
       << " s: " << e.what();
    throw RunError(os.str());
  }
  check_finite("fluid solve");
}

void CoupledSolver::compute_grain_forces(double dt, CoupledReport& report) {
  auto scope = timers_->scope("coupling: grain forces");
  auto& g = grains_.grains();
  const auto& loc = projection_.locations();
  const Index n = g.size();
  fluid_force_.assign(n, Vec3::Zero());
  drag_force_.assign(n, Vec3::Zero());
  report.max_slip = 0.0;
  for (Index p = 0; p < n; ++p) {
    Vec3 f = Vec3::Zero();
    if (loc[p].found()) {
      fluid::PointSample s = fluid_.sample(loc[p].cell, loc[p].bary);
      const double V = grain_volume(p);
      const Vec3 f_press = -V * s.grad_p;
      const Vec3 v_tilde = settings_.fixed_grains
                               ? g.v[p]
                               : Vec3(g.v[p] + dt * (settings_.gravity + f_press * g.inv_mass[p]));
      const double phi = std::max(s.phi, settings_.porosity_floor);
      const Vec3 w = s.u / phi - v_tilde;
      drag_force_[p] = ImplicitDrag::force(gamma_eff_[p], w);
      f = f_press + drag_force_[p];
      report.max_slip = std::max(report.max_slip, w.norm());
    }
    fluid_force_[p] = f;
    g.force[p] = g.mass[p] * settings_.gravity + f;
    g.torque[p] = Vec3::Zero();
  }
  force_ids_ = g.id;
  std::vector<Vec3> minus(n);
  for (Index p = 0; p < n; ++p) minus[p] = -drag_force_[p];
  reaction_ = projection_.spread(minus);
}

void CoupledSolver::advance_grains(double dt, CoupledReport& report) {
  auto scope = timers_->scope("grains (NSCD)");
  grains_.step(dt);
  report.grains = grains_.diagnostics();
  check_finite("grain step");
}

void CoupledSolver::check_finite(const char* where) const {
  auto fail = [&](const std::string& what) {
    std::ostringstream os;
    os << "divergence at step " << n_steps_ + 1 << ", t = " << time_ << " s, after " << where
       << ": " << what;
    throw RunError(os.str());
  };
  if (std::string(where) == "fluid solve") {
    for (std::size_t i = 0; i < mesh_.n_nodes(); ++i)
      if (!fluid_.velocity(i).allFinite() || !std::isfinite(fluid_.pressure(i)))
        fail("NaN in the fluid solution at node " + std::to_string(i));
  } else {
    const auto& g = grains_.grains();
    for (Index p = 0; p < g.size(); ++p)
      if (!g.x[p].allFinite() || !g.v[p].allFinite())
        fail("NaN in grain " + std::to_string(g.id[p]));
  }
}

CoupledReport CoupledSolver::step(double dt) {
  CoupledReport report;
  if (settings_.two_way) {
    phi_old_ = phi_;
    compute_porosity();  // φⁿ⁺¹ from the grains' current positions
  } else {
    auto scope = timers_->scope("coupling: porosity");
    projection_.locate(grains_.grains().x, grains_.grains().id);
  }
  compute_drag_field(dt);
  solve_fluid(dt, report);
  compute_grain_forces(dt, report);
  if (!settings_.fixed_grains) advance_grains(dt, report);
  time_ += dt;
  ++n_steps_;
  report.n_clamped = members_ ? members_->n_clamped() : projection_.n_clamped();
  report.n_outside = projection_.n_outside();
  report.min_porosity = 1.0;
  for (double f : phi_) report.min_porosity = std::min(report.min_porosity, f);
  return report;
}

}  // namespace sortflow::coupling
