#include "fluid_fem/turbulence_k_epsilon.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "core/input_error.h"
#include "fluid_fem/petsc_system.h"
#include "fluid_fem/quadrature.h"
#include "fluid_fem/turbulence_scalar_system.h"

namespace sortflow::fluid {

const char* to_string(KEpsilonBoundaryKind kind) {
  switch (kind) {
    case KEpsilonBoundaryKind::inflow:
      return "inflow";
    case KEpsilonBoundaryKind::wall:
      return "wall";
    case KEpsilonBoundaryKind::symmetry:
      return "symmetry";
    case KEpsilonBoundaryKind::open:
      return "open";
  }
  return "?";
}

std::array<double, 2> KEpsilon::inflow_values(double intensity, double velocity,
                                              double length_scale, double c_mu) {
  const double k = 1.5 * (intensity * velocity) * (intensity * velocity);
  return {k, std::pow(c_mu, 0.75) * std::pow(k, 1.5) / length_scale};
}

namespace {

using Clock = std::chrono::steady_clock;

/// ∇N_a of cell c at gr[a·D + i] (columns of J⁻ᵀ; ∇N_0 = −Σ ∇N_a).
void shape_gradients(const Mesh& mesh, Index c, double* gr) {
  const int D = mesh.dim(), NB = D + 1;
  const Index* cn = mesh.cell(c);
  Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
  for (int a = 1; a < NB; ++a) J.col(a - 1).head(D) = (mesh.node(cn[a]) - mesh.node(cn[0])).head(D);
  const Eigen::MatrixXd Gt = Eigen::MatrixXd(J.topLeftCorner(D, D)).inverse().transpose();
  for (int i = 0; i < D; ++i) {
    double s = 0.0;
    for (int a = 1; a < NB; ++a) {
      gr[a * D + i] = Gt(i, a - 1);
      s += Gt(i, a - 1);
    }
    gr[i] = -s;
  }
}

Index lowest_node(const Mesh& mesh, Index c) {
  const Index* cn = mesh.cell(c);
  return *std::min_element(cn, cn + mesh.n_cell_nodes());
}

double norm2(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}

}  // namespace

/// Mesh data computed once: per-cell gradients, measure, h and scatter positions of this
/// rank's cells; the facets of open and inflow groups; the Dirichlet nodes.
struct KEpsilon::Geometry {
  int dim = 2;
  std::vector<Index> my_cells;
  std::vector<double> grad;  ///< per my cell: (D+1)·D
  std::vector<double> volume, h;
  std::vector<long> pos;  ///< per my cell: (D+1)² value-array offsets
  struct Facet {
    std::array<Index, 3> nodes{};
    Vec3 normal = Vec3::Zero();
    double measure = 0.0;
    bool mine = false;
  };
  struct Group {
    const KEpsilonBoundary* bc = nullptr;
    std::vector<Facet> facets;
    std::vector<Index> nodes;  ///< inflow: its nodes (unique)
  };
  std::vector<Group> groups;
  std::vector<char> dirichlet;  ///< per node: an inflow node
  std::vector<Index> dirichlet_nodes;
  std::vector<double> dirichlet_k, dirichlet_eps;  ///< per Dirichlet node, this step
};

/// One scalar equation: which field, its σ, and its point physics.
struct KEpsilon::Equation {
  bool is_k = true;
  double sigma = 1.0;
  double ambient = 0.0;
  const std::vector<double>* old = nullptr;  ///< φⁿ
  const std::vector<double>* lag = nullptr;  ///< φᵐ (coefficients)
  const std::vector<double>* dirichlet = nullptr;
};

KEpsilon::KEpsilon(const Mesh& mesh, KEpsilonOptions options, MPI_Comm comm)
    : mesh_(mesh), opt_(std::move(options)), comm_(comm), geo_(std::make_unique<Geometry>()) {
  std::vector<std::string> errors;
  const int d = mesh_.dim();
  if (d != 2 && d != 3) errors.push_back("turbulence: mesh dimension must be 2 or 3");
  if (opt_.axisymmetric && d != 2) errors.push_back("turbulence: axisymmetric needs a 2D mesh");
  if (!(opt_.density > 0) || !(opt_.viscosity > 0))
    errors.push_back("turbulence: density and viscosity must be > 0");
  if (!(opt_.ambient_k > 0) || !(opt_.ambient_epsilon > 0))
    errors.push_back("turbulence.ambient_k and turbulence.ambient_epsilon must be > 0, got " +
                     std::to_string(opt_.ambient_k) + ", " + std::to_string(opt_.ambient_epsilon));
  if (!(opt_.bound_fraction > 0 && opt_.bound_fraction < 1))
    errors.push_back("turbulence: bound_fraction must be in (0, 1)");
  if (!(opt_.local_time_scale >= 0))
    errors.push_back("turbulence: local_time_scale must be >= 0");
  if (opt_.axisymmetric)
    for (const auto& x : mesh_.nodes())
      if (x[1] < -1e-12 * (mesh_.upper() - mesh_.lower()).norm()) {
        errors.push_back("turbulence: axisymmetric mesh has a node at r = y < 0");
        break;
      }
  std::set<std::string> named;
  for (const auto& bc : opt_.boundaries) {
    named.insert(bc.group);
    if (!mesh_.boundary(bc.group))
      errors.push_back("turbulence: the mesh has no physical group '" + bc.group + "'");
    if (bc.kind != KEpsilonBoundaryKind::inflow || bc.values || (bc.k > 0 && bc.epsilon > 0))
      continue;
    if (!(bc.intensity > 0 && bc.intensity <= 1))
      errors.push_back("turbulence: inflow '" + bc.group + "' intensity must be in (0, 1], got " +
                       std::to_string(bc.intensity));
    if (!(bc.length_scale > 0))
      errors.push_back("turbulence: inflow '" + bc.group + "' length_scale must be > 0 m, got " +
                       std::to_string(bc.length_scale));
  }
  for (const auto& g : mesh_.boundaries())
    if (!named.count(g.name))
      errors.push_back("turbulence: mesh boundary group '" + g.name +
                       "' has no k-epsilon condition");
  if (!errors.empty()) throw InputError(errors);

  ensure_petsc_initialized();
  if (!opt_.petsc_options.empty()) ScalarSystem::insert_options(opt_.petsc_options);
  const Index n = static_cast<Index>(mesh_.n_nodes());
  high_ = std::make_unique<ScalarSystem>(comm_, n, mesh_.adjacency_offsets(), mesh_.adjacency());
  low_ = std::make_unique<ScalarSystem>(comm_, n, mesh_.adjacency_offsets(), mesh_.adjacency());

  Geometry& g = *geo_;
  g.dim = d;
  const int nb = d + 1;
  for (Index c = 0; c < static_cast<Index>(mesh_.n_cells()); ++c) {
    if (!high_->owns(lowest_node(mesh_, c))) continue;
    g.my_cells.push_back(c);
    const std::size_t s = g.volume.size();
    g.grad.resize((s + 1) * nb * d);
    shape_gradients(mesh_, c, &g.grad[s * nb * d]);
    const double V = mesh_.cell_volume(c);
    g.volume.push_back(V);
    g.h.push_back(d == 2 ? std::sqrt(4.0 * V / M_PI) : std::cbrt(6.0 * V / M_PI));
    const Index* cn = mesh_.cell(c);
    for (int a = 0; a < nb; ++a)
      for (int b = 0; b < nb; ++b) g.pos.push_back(high_->offset(cn[a], cn[b]));
  }
  g.dirichlet.assign(n, 0);
  std::vector<char> on_wall(n, 0);  // a node of a wall group is no inflow node (the lip)
  for (const auto& bc : opt_.boundaries)
    if (bc.kind == KEpsilonBoundaryKind::wall) {
      const BoundaryGroup& bg = *mesh_.boundary(bc.group);
      for (std::size_t f = 0; f < bg.n_facets(); ++f)
        for (int j = 0; j < d; ++j) on_wall[bg.facet_nodes[f * d + j]] = 1;
    }
  for (const auto& bc : opt_.boundaries) {
    const BoundaryGroup& bg = *mesh_.boundary(bc.group);
    Geometry::Group grp;
    grp.bc = &bc;
    for (std::size_t f = 0; f < bg.n_facets(); ++f) {
      Geometry::Facet fc;
      for (int j = 0; j < d; ++j) fc.nodes[j] = bg.facet_nodes[f * d + j];
      fc.normal = bg.facet_normal[f];
      fc.measure = bg.facet_measure[f];
      fc.mine = high_->owns(lowest_node(mesh_, bg.facet_cell[f]));
      grp.facets.push_back(fc);
      if (bc.kind == KEpsilonBoundaryKind::inflow)
        for (int j = 0; j < d; ++j)
          if (!on_wall[fc.nodes[j]]) grp.nodes.push_back(fc.nodes[j]);
    }
    std::sort(grp.nodes.begin(), grp.nodes.end());
    grp.nodes.erase(std::unique(grp.nodes.begin(), grp.nodes.end()), grp.nodes.end());
    for (Index i : grp.nodes)
      if (!g.dirichlet[i]) {
        g.dirichlet[i] = 1;
        g.dirichlet_nodes.push_back(i);
      }
    g.groups.push_back(std::move(grp));
  }
  g.dirichlet_k.assign(g.dirichlet_nodes.size(), opt_.ambient_k);
  g.dirichlet_eps.assign(g.dirichlet_nodes.size(), opt_.ambient_epsilon);

  k_.assign(n, opt_.ambient_k);
  eps_.assign(n, opt_.ambient_epsilon);
  update_nu_t();
}

KEpsilon::~KEpsilon() = default;

void KEpsilon::set_state(const std::vector<double>& k, const std::vector<double>& epsilon) {
  if (k.size() != mesh_.n_nodes() || epsilon.size() != mesh_.n_nodes())
    throw std::invalid_argument("KEpsilon::set_state: one value per node expected");
  for (std::size_t i = 0; i < k.size(); ++i)
    if (!(k[i] > 0) || !(epsilon[i] > 0))
      throw std::invalid_argument("KEpsilon::set_state: k and epsilon must be > 0 at every node");
  k_ = k;
  eps_ = epsilon;
  update_nu_t();
}

void KEpsilon::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  ck.put(prefix + "k", k_);
  ck.put(prefix + "epsilon", eps_);
  ck.put(prefix + "nu_t", nu_t_);
  ck.put(prefix + "time", time_);
  ck.put(prefix + "n_steps", n_steps_);
}

void KEpsilon::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  std::vector<double> k, eps, nu_t;
  ck.get(prefix + "k", k);
  ck.get(prefix + "epsilon", eps);
  ck.get(prefix + "nu_t", nu_t);
  const std::size_t n = mesh_.n_nodes();
  if (k.size() != n || eps.size() != n || nu_t.size() != n)
    throw InputError("checkpoint " + ck.path().string() + ": its k-epsilon fields have " + std::to_string(k.size()) +
                     " nodes, this mesh " + std::to_string(n) + " (another mesh?)");
  k_ = std::move(k);
  eps_ = std::move(eps);
  nu_t_ = std::move(nu_t);
  ck.get(prefix + "time", time_);
  ck.get(prefix + "n_steps", n_steps_);
}

void KEpsilon::update_nu_t() {
  nu_t_.resize(k_.size());
  const double cmu = opt_.constants.c_mu;
  for (std::size_t i = 0; i < k_.size(); ++i) nu_t_[i] = cmu * k_[i] * k_[i] / eps_[i];
}

/// Inflow values of this step at every Dirichlet node (a group's bulk normal speed from u).
void KEpsilon::update_dirichlet(const std::vector<Vec3>& u) {
  Geometry& g = *geo_;
  const int d = g.dim;
  const auto rule = simplex_rule(d - 1, 2);
  std::map<Index, std::size_t> slot;
  for (std::size_t s = 0; s < g.dirichlet_nodes.size(); ++s) slot[g.dirichlet_nodes[s]] = s;
  std::vector<char> done(g.dirichlet_nodes.size(), 0);
  for (const auto& grp : g.groups) {
    const KEpsilonBoundary& bc = *grp.bc;
    if (bc.kind != KEpsilonBoundaryKind::inflow) continue;
    std::array<double, 2> v{bc.k, bc.epsilon};
    if (!bc.values && !(bc.k > 0 && bc.epsilon > 0)) {
      double U = bc.reference_velocity;
      if (!(U > 0)) {
        double flux = 0.0, area = 0.0;  // replicated data: the same on every rank
        for (const auto& f : grp.facets)
          for (const auto& q : rule) {
            Vec3 uq = Vec3::Zero(), xq = Vec3::Zero();
            for (int j = 0; j < d; ++j) {
              uq += q.bary[j] * u[f.nodes[j]];
              xq += q.bary[j] * mesh_.node(f.nodes[j]);
            }
            const double w = q.weight * f.measure * (opt_.axisymmetric ? xq[1] : 1.0);
            flux += w * uq.dot(f.normal);
            area += w;
          }
        U = area > 0 ? std::abs(flux) / area : 0.0;
      }
      v = inflow_values(bc.intensity, U, bc.length_scale, opt_.constants.c_mu);
      if (v[0] < opt_.ambient_k)  // still supply (U ≈ 0): the room's turbulence
        v = {opt_.ambient_k, opt_.ambient_epsilon};
    }
    for (Index i : grp.nodes) {
      const std::size_t s = slot[i];
      if (done[s]) continue;  // a node of two inflow groups: the first one
      done[s] = 1;
      const auto vi = bc.values ? bc.values(mesh_.node(i)) : v;
      g.dirichlet_k[s] = vi[0];
      g.dirichlet_eps[s] = vi[1];
    }
  }
}

VelocityInvariants velocity_invariants(const Mat3& G, int dim, double hoop) {
  Mat3 Gf = Mat3::Zero();
  Gf.topLeftCorner(dim, dim) = G.topLeftCorner(dim, dim);
  if (dim == 2) Gf(2, 2) = hoop;
  const Mat3 S = 0.5 * (Gf + Gf.transpose()), W = 0.5 * (Gf - Gf.transpose());
  VelocityInvariants out;
  out.strain_squared = 2.0 * (S.array() * S.array()).sum();
  out.pope = (W * W * S).trace();
  return out;
}

namespace {

/// The lagged coefficients of one equation at a quadrature point.
struct PointCoefficients {
  double gamma = 0.0;   ///< implicit sink coefficient (1/s)
  double source = 0.0;  ///< explicit source ≥ 0
  double diffusivity = 0.0;
  Eigen::Vector3d grad_diffusivity = Eigen::Vector3d::Zero();
};

/// Element matrices and right-hand sides of both discretisations (H, L) of one equation.
template <int D>
struct CellAssembly {
  static constexpr int NB = D + 1;
  double AH[NB][NB], AL[NB][NB], bH[NB], bL[NB];
};

}  // namespace

void KEpsilon::solve_equation(const Equation& eq, const std::vector<Vec3>& u, double inv_dt,
                              std::vector<double>& phi, KEpsilonReport& report, long& n_bounded) {
  const Geometry& g = *geo_;
  const int d = g.dim, nb = d + 1;
  const KEpsilonConstants& C = opt_.constants;
  const double nu = opt_.viscosity / opt_.density;
  const bool axi = opt_.axisymmetric;
  const double ka = opt_.ambient_k, ea = opt_.ambient_epsilon;
  const double lts = opt_.local_time_scale;
  const auto* mms = eq.is_k ? &opt_.k_source : &opt_.epsilon_source;
  const bool has_mms = static_cast<bool>(*mms);
  const std::vector<double>& old = *eq.old;
  const std::vector<double>& lag = *eq.lag;
  high_->begin();
  low_->begin();
  double* vh = high_->values();
  double* vl = low_->values();
  double* rh = high_->rhs();
  double* rl = low_->rhs();
  const auto rule = simplex_rule(d, 2);

  // Point physics: γ (implicit), s⁺ (explicit), Γ and ∇Γ from the lagged k, ε.
  auto coefficients = [&](double kq, double eq_, const Eigen::Vector3d& gk,
                          const Eigen::Vector3d& ge, double s2, double xp, double lagq,
                          const Vec3& x) {
    PointCoefficients pc;
    const double nut = C.c_mu * kq * kq / eq_;
    pc.diffusivity = nu + nut / eq.sigma;
    pc.grad_diffusivity = (C.c_mu / eq.sigma) * (2.0 * kq / eq_ * gk - kq * kq / (eq_ * eq_) * ge);
    double signed_src = has_mms ? (*mms)(x) : 0.0;
    if (eq.is_k) {
      pc.gamma = eq_ / kq;
      pc.source = nut * s2 + (opt_.sustain_ambient ? ea : 0.0);
    } else {
      pc.gamma = C.c2 * eq_ / kq;
      pc.source = C.c1 * C.c_mu * kq * s2 + (opt_.sustain_ambient ? C.c2 * ea * ea / ka : 0.0);
      if (opt_.pope_correction) {  // C₃ χ ε²/k, |χ| ≤ χ_max
        const double T = kq / eq_;
        const double chi = std::clamp(T * T * T * xp, -opt_.pope_chi_max, opt_.pope_chi_max);
        signed_src += C.c3 * chi * eq_ * eq_ / kq;
      }
    }
    pc.source += std::max(signed_src, 0.0);
    pc.gamma += std::max(-signed_src, 0.0) / lagq;  // Patankar: −s⁻ φⁿ⁺¹/φᵐ
    return pc;
  };

  auto cell_loop = [&](auto dim_tag) {
    constexpr int D = decltype(dim_tag)::value, NB = D + 1;
    using VecD = Eigen::Matrix<double, D, 1>;
    CellAssembly<D> e;
    for (std::size_t s = 0; s < g.my_cells.size(); ++s) {
      const Index* cn = mesh_.cell(g.my_cells[s]);
      const double* gr = &g.grad[s * NB * D];
      const double V = g.volume[s], h = g.h[s];
      VecD gradN[NB];
      Mat3 G = Mat3::Zero();
      Eigen::Vector3d gk = Eigen::Vector3d::Zero(), ge = Eigen::Vector3d::Zero();
      for (int a = 0; a < NB; ++a) {
        for (int i = 0; i < D; ++i) gradN[a][i] = gr[a * D + i];
        G.topLeftCorner<D, D>() += u[cn[a]].template head<D>() * gradN[a].transpose();
        gk.head<D>() += k_lag_[cn[a]] * gradN[a];
        ge.head<D>() += eps_lag_[cn[a]] * gradN[a];
      }
      std::fill(&e.AH[0][0], &e.AH[0][0] + NB * NB, 0.0);
      std::fill(&e.AL[0][0], &e.AL[0][0] + NB * NB, 0.0);
      std::fill(e.bH, e.bH + NB, 0.0);
      std::fill(e.bL, e.bL + NB, 0.0);
      double gal[NB][NB] = {};
      double lumped[NB] = {};
      for (const auto& q : rule) {
        double kq = 0, eq_ = 0, oq = 0, lq = 0;
        Vec3 uq = Vec3::Zero(), xq = Vec3::Zero();
        for (int a = 0; a < NB; ++a) {
          const double N = q.bary[a];
          kq += N * k_lag_[cn[a]];
          eq_ += N * eps_lag_[cn[a]];
          oq += N * old[cn[a]];
          lq += N * lag[cn[a]];
          uq += N * u[cn[a]];
          xq += N * mesh_.node(cn[a]);
        }
        const double r = axi ? xq[1] : 1.0;
        const double w = q.weight * V * r;
        const VelocityInvariants vi = velocity_invariants(G, D, axi ? uq[1] / xq[1] : 0.0);
        const PointCoefficients pc =
            coefficients(kq, eq_, gk, ge, vi.strain_squared, vi.pope, lq, xq);
        const VecD ud = uq.template head<D>();
        double ugN[NB], op[NB];
        for (int a = 0; a < NB; ++a) ugN[a] = ud.dot(gradN[a]);
        // local pseudo-time (steady runs): 1/Δt_loc = max(1/Δt, ε/(c k)) in the mass terms
        const double idt = lts > 0 ? std::max(inv_dt, eq_ / (lts * kq)) : inv_dt;
        const double Gam = pc.diffusivity, sp = ud.norm();
        double tS = (2 * sp / h) * (2 * sp / h) + (4 * Gam / (h * h)) * (4 * Gam / (h * h)) +
                    pc.gamma * pc.gamma + 4 * inv_dt * inv_dt;
        const double tau = 1.0 / std::sqrt(tS);
        for (int b = 0; b < NB; ++b) {
          op[b] = (idt + pc.gamma) * q.bary[b] + ugN[b] -
                  pc.grad_diffusivity.head<D>().dot(gradN[b]) -
                  (axi ? Gam / xq[1] * gradN[b][1] : 0.0);
        }
        const double rhs_point = idt * oq + pc.source;
        for (int a = 0; a < NB; ++a) {
          const double Na = q.bary[a];
          for (int b = 0; b < NB; ++b) {
            gal[a][b] += w * (Na * ugN[b] + Gam * gradN[a].dot(gradN[b]));
            e.AH[a][b] += w * ((idt + pc.gamma) * Na * q.bary[b] + tau * ugN[a] * op[b]);
          }
          e.bH[a] += w * (Na + tau * ugN[a]) * rhs_point;
          lumped[a] += w * (idt + pc.gamma) * Na;
          e.bL[a] += w * Na * (idt * old[cn[a]] + pc.source);
        }
      }
      // H = Galerkin + mass/reaction + SUPG; L = Galerkin + discrete upwinding + lumped diag
      for (int a = 0; a < NB; ++a)
        for (int b = 0; b < NB; ++b) {
          e.AH[a][b] += gal[a][b];
          if (a == b) continue;
          const double dab = std::max({0.0, gal[a][b], gal[b][a]});
          e.AL[a][b] = gal[a][b] - dab;
          e.AL[a][a] += dab;
        }
      for (int a = 0; a < NB; ++a) e.AL[a][a] += gal[a][a] + lumped[a];
      const long* pos = &g.pos[s * NB * NB];
      for (int a = 0; a < NB; ++a) {
        if (g.dirichlet[cn[a]]) continue;
        for (int b = 0; b < NB; ++b) {
          vh[pos[a * NB + b]] += e.AH[a][b];
          vl[pos[a * NB + b]] += e.AL[a][b];
        }
        rh[cn[a]] += e.bH[a];
        rl[cn[a]] += e.bL[a];
      }
    }
  };
  if (d == 2)
    cell_loop(std::integral_constant<int, 2>{});
  else
    cell_loop(std::integral_constant<int, 3>{});

  // Open boundaries: backflow brings the ambient value, + ∫ (u·n)⁻ (φ − φ_a) w, lumped.
  const auto frule = simplex_rule(d - 1, 2);
  for (const auto& grp : g.groups) {
    if (grp.bc->kind != KEpsilonBoundaryKind::open) continue;
    for (const auto& f : grp.facets) {
      if (!f.mine) continue;
      for (const auto& q : frule) {
        Vec3 uq = Vec3::Zero(), xq = Vec3::Zero();
        for (int j = 0; j < d; ++j) {
          uq += q.bary[j] * u[f.nodes[j]];
          xq += q.bary[j] * mesh_.node(f.nodes[j]);
        }
        const double back = std::max(0.0, -uq.dot(f.normal));
        if (back == 0.0) continue;
        const double w = q.weight * f.measure * (axi ? xq[1] : 1.0) * back;
        for (int j = 0; j < d; ++j) {
          const Index i = f.nodes[j];
          if (g.dirichlet[i]) continue;
          const long p = high_->offset(i, i);
          vh[p] += w * q.bary[j];
          vl[p] += w * q.bary[j];
          rh[i] += w * q.bary[j] * eq.ambient;
          rl[i] += w * q.bary[j] * eq.ambient;
        }
      }
    }
  }
  // Dirichlet rows (owner only): x_i = value.
  for (std::size_t s = 0; s < g.dirichlet_nodes.size(); ++s) {
    const Index i = g.dirichlet_nodes[s];
    if (!high_->owns(i)) continue;
    const long p = high_->offset(i, i);
    vh[p] = vl[p] = 1.0;
    rh[i] = rl[i] = (*eq.dirichlet)[s];
  }
  (void)nb;

  phi_h_ = phi;
  phi_l_ = phi;
  const ScalarSolveResult sh = high_->solve(phi_h_);
  const ScalarSolveResult sl = low_->solve(phi_l_);
  low_->jacobi_sweep_from_positive_part(phi_l_);  // φ_L,i ≥ b_i/a_ii > 0 exactly
  report.converged = report.converged && sh.converged && sl.converged;
  report.ksp_iterations += sh.iterations + sl.iterations;
  const double theta = opt_.bound_fraction;
  for (std::size_t i = 0; i < phi.size(); ++i) {
    const double bound = theta * phi_l_[i];
    if (phi_h_[i] >= bound) {
      phi[i] = phi_h_[i];
    } else {  // a troubled node: the bound (continuous in φ_H)
      phi[i] = bound;
      ++n_bounded;
    }
  }
}

KEpsilonReport KEpsilon::step(const std::vector<Vec3>& u, double dt, int picard) {
  const auto t0 = Clock::now();
  if (u.size() != mesh_.n_nodes())
    throw std::invalid_argument("KEpsilon::step: one velocity per node expected");
  if (!(dt > 0)) throw std::invalid_argument("KEpsilon::step: dt must be > 0");
  if (std::isinf(dt) && !opt_.sustain_ambient)
    throw std::invalid_argument("KEpsilon::step: dt = inf needs sustain_ambient");
  const double inv_dt = std::isinf(dt) ? 0.0 : 1.0 / dt;
  update_dirichlet(u);
  k_old_ = k_;
  eps_old_ = eps_;
  KEpsilonReport rep;
  for (int m = 0; m < std::max(picard, 1); ++m) {
    k_lag_ = k_;
    eps_lag_ = eps_;
    Equation ek{true, opt_.constants.sigma_k, opt_.ambient_k, &k_old_, &k_lag_, &geo_->dirichlet_k};
    Equation ee{false,     opt_.constants.sigma_epsilon, opt_.ambient_epsilon, &eps_old_,
                &eps_lag_, &geo_->dirichlet_eps};
    rep.n_bounded_k = rep.n_bounded_epsilon = 0;
    solve_equation(ek, u, inv_dt, k_, rep, rep.n_bounded_k);
    solve_equation(ee, u, inv_dt, eps_, rep, rep.n_bounded_epsilon);
  }
  update_nu_t();
  std::vector<double> dk(k_.size()), de(k_.size());
  for (std::size_t i = 0; i < k_.size(); ++i) {
    dk[i] = k_[i] - k_old_[i];
    de[i] = eps_[i] - eps_old_[i];
  }
  rep.change_k = norm2(dk) / norm2(k_);
  rep.change_epsilon = norm2(de) / norm2(eps_);
  rep.min_k = *std::min_element(k_.begin(), k_.end());
  rep.min_epsilon = *std::min_element(eps_.begin(), eps_.end());
  rep.max_nu_t = *std::max_element(nu_t_.begin(), nu_t_.end());
  if (!std::isinf(dt)) time_ += dt;
  ++n_steps_;
  rep.n_steps = 1;
  rep.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

KEpsilonReport KEpsilon::solve_steady(const std::vector<Vec3>& u, double dt, double tolerance,
                                      int max_steps) {
  const auto t0 = Clock::now();
  KEpsilonReport rep;
  int its = 0;
  bool ok = true;
  for (int s = 0; s < max_steps; ++s) {
    rep = step(u, dt);
    its += rep.ksp_iterations;
    ok = ok && rep.converged;
    rep.n_steps = s + 1;
    if (std::max(rep.change_k, rep.change_epsilon) <= tolerance) break;
  }
  rep.ksp_iterations = its;
  rep.converged = ok && std::max(rep.change_k, rep.change_epsilon) <= tolerance;
  rep.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

std::string KEpsilon::solver_description() const {
  return high_->solver_description();
}

}  // namespace sortflow::fluid
