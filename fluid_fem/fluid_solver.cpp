#include "fluid_fem/fluid_solver.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <stdexcept>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/input_error.h"
#include "fluid_fem/petsc_system.h"
#include "fluid_fem/quadrature.h"
#include "fluid_fem/vans_kernels.h"

namespace sortflow::fluid {

const char* to_string(BoundaryKind kind) {
  switch (kind) {
    case BoundaryKind::wall:
      return "wall";
    case BoundaryKind::slip:
      return "slip";
    case BoundaryKind::inflow:
      return "inflow";
    case BoundaryKind::pressure:
      return "pressure";
  }
  return "?";
}

const char* to_string(WallPenaltyForm form) {
  return form == WallPenaltyForm::paper ? "paper" : "isotropic";
}

NitscheCoefficients nitsche_coefficients(const BoundaryCondition& bc) {
  NitscheCoefficients c;
  c.tangential = bc.penalty;
  if (bc.normal_penalty >= 0)
    c.normal = bc.normal_penalty;
  else if (bc.kind == BoundaryKind::wall && bc.penalty_form == WallPenaltyForm::paper)
    c.normal = 2.0 * bc.penalty;
  else
    c.normal = bc.penalty;
  return c;
}

const char* to_string(Turbulence t) {
  switch (t) {
    case Turbulence::none:
      return "none";
    case Turbulence::uniform:
      return "uniform";
    case Turbulence::k_epsilon:
      return "k_epsilon";
  }
  return "?";
}

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
/// d[l] += s[l], l < N: two doubles at a time on x86-64 (SSE2 is part of the base ISA;
/// GCC -O3 left the plain loop scalar in the scatter)
template <int N>
inline void add_block(double* __restrict d, const double* __restrict s) {
#if defined(__SSE2__)
  int l = 0;
  for (; l + 2 <= N; l += 2)
    _mm_storeu_pd(d + l, _mm_add_pd(_mm_loadu_pd(d + l), _mm_loadu_pd(s + l)));
  if (l < N) d[l] += s[l];
#else
  for (int l = 0; l < N; ++l) d[l] += s[l];
#endif
}
Vec3 eval3(const VectorExpression& e, const Vec3& x, double t) {
  Vec3 v = Vec3::Zero();
  for (std::size_t i = 0; i < e.size() && i < 3; ++i) v[i] = e[i](x[0], x[1], x[2], t);
  return v;
}

/// u_n(x, t) of an inflow (positive into the domain): its table of t if given, else its
/// expression.
double inflow_normal_speed(const BoundaryCondition& bc, const Vec3& x, double t) {
  return bc.normal_velocity_table.empty() ? bc.normal_velocity(x[0], x[1], x[2], t)
                                          : bc.normal_velocity_table(t);
}

/// The superficial velocity u_Γ(x, t) an inflow imposes: −u_n n + (v_t − (v_t·n) n), or its
/// velocity function.
Vec3 inflow_velocity(const BoundaryCondition& bc, const Vec3& x, const Vec3& n, double t) {
  if (bc.velocity_function) return bc.velocity_function(x, t);
  const Vec3 vt = eval3(bc.tangential_velocity, x, t);
  const double un = inflow_normal_speed(bc, x, t);
  return -un * n + (vt - vt.dot(n) * n);
}

/// ∇N_a of cell c at gr[a·D + i]: ∇N_1..∇N_D are the columns of J⁻ᵀ, J = [x_1 − x_0 ..
/// x_D − x_0], and ∇N_0 = −Σ_{a≥1} ∇N_a (the N_a sum to 1).
void shape_gradients(const Mesh& mesh, Index c, double* gr) {
  const int D = mesh.dim(), NB = D + 1;
  const Index* cn = mesh.cell(c);
  Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
  for (int a = 1; a < NB; ++a) J.col(a - 1).head(D) = (mesh.node(cn[a]) - mesh.node(cn[0])).head(D);
  Eigen::MatrixXd Jd = J.topLeftCorner(D, D);
  Eigen::MatrixXd Gt = Jd.inverse().transpose();  // columns: ∇N_1..∇N_D
  for (int i = 0; i < D; ++i) {
    double s = 0.0;
    for (int a = 1; a < NB; ++a) {
      gr[a * D + i] = Gt(i, a - 1);
      s += Gt(i, a - 1);
    }
    gr[i] = -s;
  }
}

/// The element length h of τ and τ_c (Stabilisation::element_size): the longest edge, or the
/// diameter of the ball of the cell's measure, (4|K|/π)^½ in 2D, (6|K|/π)^⅓ in 3D.
double element_length(const Mesh& mesh, Index c, ElementSize size) {
  const double vol = mesh.cell_volume(c);
  return size == ElementSize::longest_edge
             ? mesh.cell_diameter(c)
             : (mesh.dim() == 2 ? std::sqrt(4.0 * vol / M_PI) : std::cbrt(6.0 * vol / M_PI));
}

/// ∇N_a, |K| and h of every cell.
template <int D>
void compute_cell_geometry(const Mesh& mesh, ElementSize size,
                           std::vector<CellGeometry<D>>& cells) {
  cells.resize(mesh.n_cells());
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Index ci = static_cast<Index>(c);
    shape_gradients(mesh, ci, cells[c].grad);
    cells[c].volume = mesh.cell_volume(ci);
    cells[c].h = element_length(mesh, ci, size);
  }
}

/// The lowest node of cell c: its owner assembles the cell.
Index lowest_node(const Mesh& mesh, Index c) {
  const Index* cn = mesh.cell(c);
  Index lowest = cn[0];
  for (int a = 1; a < mesh.n_cell_nodes(); ++a) lowest = std::min(lowest, cn[a]);
  return lowest;
}
}  // namespace

struct FluidSolver::Geometry {
  /// per cell, computed once per mesh: ∇N_a, |K|, h (one of the two is used, by dimension)
  std::vector<CellGeometry<2>> cells2;
  std::vector<CellGeometry<3>> cells3;
  std::vector<Index> my_cells;  ///< cells assembled on this rank
  /// per my cell: (D+1)² block offsets into the value array (32 bits: half the memory and
  /// the traffic of 64-bit offsets; the constructor checks that they fit)
  std::vector<std::int32_t> pos;
  std::vector<Index> my_cell_slot;  ///< cell -> index in my_cells (-1: other rank)
  template <int D>
  const std::vector<CellGeometry<D>>& cells() const {
    if constexpr (D == 2)
      return cells2;
    else
      return cells3;
  }
  /// ∇N_a of cell c at [a·d + i]; |K|; h
  const double* grad(Index c, int d) const { return d == 2 ? cells2[c].grad : cells3[c].grad; }
  double volume(Index c, int d) const { return d == 2 ? cells2[c].volume : cells3[c].volume; }
  struct Facet {
    Index cell = 0;
    std::array<int, 3> local{};
    Vec3 normal = Vec3::Zero();
    double measure = 0.0, h_n = 0.0;
    std::array<Vec3, 3> qp{};
    bool axisymmetric = false;  ///< quadrature weights × r (= qp[q].y)
    /// the kernels' view of the facet: its local nodes in the cell, |F| (and the radii)
    template <int D>
    FacetData<D> data() const {
      FacetData<D> fd;
      for (int j = 0; j < D; ++j) fd.local[j] = local[j];
      fd.measure = measure;
      if (axisymmetric) {
        fd.axisymmetric = true;
        for (int q = 0; q < 3; ++q) fd.radius[q] = qp[q][1];
      }
      return fd;
    }
  };
  struct Group {
    const BoundaryCondition* bc = nullptr;
    std::vector<Facet> facets;  ///< this rank's facets
  };
  std::vector<Group> groups;
  /// per my cell (slot s): its boundary facets, as (group, facet) indices
  /// cell_facets[cell_facet_off[s] .. cell_facet_off[s + 1])
  std::vector<Index> cell_facet_off;
  std::vector<std::pair<int, Index>> cell_facets;

  void build_cells(const Mesh& mesh, ElementSize size, const PetscSystem& sys);
  void build_block_positions(const Mesh& mesh, PetscSystem& sys);
  void build_facets(const Mesh& mesh, const std::vector<BoundaryCondition>& conditions,
                    bool axisymmetric);
  static Facet make_facet(const Mesh& mesh, const BoundaryGroup& bg, std::size_t f,
                          bool axisymmetric);
  void index_cell_facets();
};

FluidSolver::FluidSolver(const Mesh& mesh, FluidProblem problem, MPI_Comm comm)
    : mesh_(mesh),
      problem_(std::move(problem)),
      comm_(comm),
      dim_(mesh.dim()),
      bs_(mesh.dim() + 1) {
  if (dim_ != 2 && dim_ != 3) throw InputError("fluid: mesh dimension must be 2 or 3");
  // Every mesh boundary group needs a condition and every condition a mesh group.
  std::vector<std::string> errors;
  std::set<std::string> named;
  for (const auto& bc : problem_.boundaries) {
    named.insert(bc.group);
    if (!mesh_.boundary(bc.group))
      errors.push_back("boundary." + bc.group + ": the mesh has no physical group '" + bc.group +
                       "'");
  }
  for (const auto& g : mesh_.boundaries())
    if (!named.count(g.name))
      errors.push_back("boundary." + g.name + ": mesh boundary group '" + g.name +
                       "' has no boundary condition (kind)");
  if (!errors.empty()) throw InputError(errors);

  const Index n = static_cast<Index>(mesh_.n_nodes());
  ensure_petsc_initialized();
  if (!problem_.petsc_options.empty()) PetscSystem::insert_options(problem_.petsc_options);
  // Direct solver (MUMPS) where its fill stays small: 2D up to 200k dofs, 3D up to 4000
  // (3D factorisations grow fast; GMRES + ILU/ASM is faster beyond that).
  const long direct_limit = dim_ == 2 ? 200000 : 4000;
  sys_ = std::make_unique<PetscSystem>(comm_, n, bs_, mesh_.adjacency_offsets(), mesh_.adjacency(),
                                       direct_limit);
  x_.assign(static_cast<std::size_t>(n) * bs_, 0.0);
  x_n_ = x_nm1_ = x_;
  phi_.assign(n, 1.0);
  phi_n_ = phi_;
  phidot_.assign(n, 0.0);
  hist_.assign(static_cast<std::size_t>(n) * dim_, 0.0);
  force_.assign(n, Vec3::Zero());
  gamma_.assign(n, 0.0);
  axisymmetric_ = problem_.geometry == FlowGeometry::axisymmetric;
  if (axisymmetric_) check_axisymmetric();
  build_geometry();

  bool has_pressure = false;
  for (const auto& bc : problem_.boundaries) has_pressure |= bc.kind == BoundaryKind::pressure;
  using MP = FluidProblem::MeanPressure;
  closed_ = problem_.mean_pressure == MP::on ||
            (problem_.mean_pressure == MP::automatic && !has_pressure);
  if (closed_) pinned_.push_back(static_cast<long>(0) * bs_ + dim_);
  for (Index a : axis_nodes_) pinned_.push_back(static_cast<long>(a) * bs_ + 1);
  if (problem_.turbulence == Turbulence::uniform) set_uniform_eddy_viscosity(time_);
}

void FluidSolver::set_uniform_eddy_viscosity(double t) {
  std::vector<double> nu(mesh_.n_nodes());
  for (std::size_t i = 0; i < nu.size(); ++i) {
    const Vec3& x = mesh_.node(static_cast<Index>(i));
    nu[i] = problem_.eddy_viscosity(x[0], x[1], x[2], t);
    if (!(nu[i] >= 0.0) || !std::isfinite(nu[i]))
      throw InputError("fluid.eddy_viscosity = \"" + problem_.eddy_viscosity.text() + "\" is " +
                       std::to_string(nu[i]) + " at node " + std::to_string(i) + " (" +
                       std::to_string(x[0]) + ", " + std::to_string(x[1]) + ", " +
                       std::to_string(x[2]) + "), t = " + std::to_string(t) +
                       " s; it must be finite and >= 0 (m^2/s)");
  }
  nu_t_ = std::move(nu);
}

/// Axisymmetric input: a 2D mesh in y = r ≥ 0, gravity along the axis; collects the axis nodes.
void FluidSolver::check_axisymmetric() {
  if (dim_ != 2)
    throw InputError(
        "fluid.geometry = \"axisymmetric\" needs a 2D mesh (x the axis, y = r), got a " +
        std::to_string(dim_) + "D mesh");
  double extent = 0.0;
  for (const Vec3& x : mesh_.nodes())
    extent = std::max(extent, x.head<2>().lpNorm<Eigen::Infinity>());
  const double tol = 1e-12 * std::max(extent, 1e-300);
  for (std::size_t i = 0; i < mesh_.n_nodes(); ++i) {
    const double r = mesh_.node(static_cast<Index>(i))[1];
    if (r < -tol)
      throw InputError("fluid.geometry = \"axisymmetric\": mesh node " + std::to_string(i) +
                       " has y = r = " + std::to_string(r) + " < 0 (the mesh must lie in y >= 0)");
    if (r <= tol) axis_nodes_.push_back(static_cast<Index>(i));
  }
  if (problem_.properties.gravity[1] != 0.0 || problem_.properties.gravity[2] != 0.0)
    throw InputError(
        "fluid.gravity must lie along the axis (x) with fluid.geometry = "
        "\"axisymmetric\", got [" +
        std::to_string(problem_.properties.gravity[0]) + ", " +
        std::to_string(problem_.properties.gravity[1]) + ", ...]");
}

double FluidSolver::cell_viscosity(Index c) const {
  const double mu = problem_.properties.viscosity;
  if (nu_t_.empty()) return mu;
  const Index* cn = mesh_.cell(c);
  double s = 0.0;
  for (int a = 0; a <= dim_; ++a) s += nu_t_[cn[a]];
  return mu + problem_.properties.density * s / (dim_ + 1);
}

void FluidSolver::set_eddy_viscosity(std::vector<double> nu_t) {
  if (!nu_t.empty() && nu_t.size() != mesh_.n_nodes())
    throw std::invalid_argument("fluid: eddy viscosity size " + std::to_string(nu_t.size()) +
                                ", mesh has " + std::to_string(mesh_.n_nodes()) + " nodes");
  for (double v : nu_t)
    if (!(v >= 0.0) || !std::isfinite(v))
      throw std::invalid_argument("fluid: eddy viscosity must be finite and >= 0, got " +
                                  std::to_string(v));
  nu_t_ = std::move(nu_t);
}

FluidSolver::~FluidSolver() = default;

void FluidSolver::build_geometry() {
  geo_ = std::make_unique<Geometry>();
  geo_->build_cells(mesh_, problem_.stabilisation.element_size, *sys_);
  geo_->build_block_positions(mesh_, *sys_);
  geo_->build_facets(mesh_, problem_.boundaries, axisymmetric_);
  geo_->index_cell_facets();
}

/// ∇N_a, |K|, h of every cell, and the cells this rank assembles (those whose lowest node
/// it owns).
void FluidSolver::Geometry::build_cells(const Mesh& mesh, ElementSize size,
                                        const PetscSystem& sys) {
  if (mesh.dim() == 2)
    compute_cell_geometry<2>(mesh, size, cells2);
  else
    compute_cell_geometry<3>(mesh, size, cells3);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (sys.owner(lowest_node(mesh, static_cast<Index>(c))) == sys.rank())
      my_cells.push_back(static_cast<Index>(c));
}

/// Per cell of this rank, where its (D+1)² node blocks lie in the matrix's value array; the
/// rows this rank adds into.
void FluidSolver::Geometry::build_block_positions(const Mesh& mesh, PetscSystem& sys) {
  const int NB = mesh.n_cell_nodes();
  if (sys.n_nonzeros() > std::numeric_limits<std::int32_t>::max())
    throw std::runtime_error("fluid: more than 2^31 matrix entries on one rank; use more ranks");
  my_cell_slot.assign(mesh.n_cells(), -1);
  std::vector<char> touched(mesh.n_nodes(), 0);
  pos.reserve(my_cells.size() * NB * NB);
  for (std::size_t s = 0; s < my_cells.size(); ++s) {
    const Index c = my_cells[s];
    const Index* cn = mesh.cell(c);
    my_cell_slot[c] = static_cast<Index>(s);
    for (int a = 0; a < NB; ++a) {
      touched[cn[a]] = 1;
      for (int b = 0; b < NB; ++b)
        pos.push_back(static_cast<std::int32_t>(sys.block_offset(cn[a], cn[b])));
    }
  }
  sys.set_touched_rows(touched);
}

/// This rank's facets of every boundary group, in the order of their cells, so that the
/// assembly (cell by cell) reads each group's facets front to back instead of at random (a
/// cache miss per facet otherwise).
void FluidSolver::Geometry::build_facets(const Mesh& mesh,
                                         const std::vector<BoundaryCondition>& conditions,
                                         bool axisymmetric) {
  for (const auto& bc : conditions) {
    Group grp;
    grp.bc = &bc;
    const BoundaryGroup* bg = mesh.boundary(bc.group);
    for (std::size_t f = 0; f < bg->n_facets(); ++f)
      if (my_cell_slot[bg->facet_cell[f]] >= 0)
        grp.facets.push_back(make_facet(mesh, *bg, f, axisymmetric));
    std::stable_sort(grp.facets.begin(), grp.facets.end(), [this](const Facet& x, const Facet& y) {
      return my_cell_slot[x.cell] < my_cell_slot[y.cell];
    });
    groups.push_back(std::move(grp));
  }
}

/// Facet f of group bg: its local nodes in its cell, n, |F|, the cell height over it
/// h_n = D |K| / |F|, and its quadrature points x_q = Σ_j λ_qj x_j.
FluidSolver::Geometry::Facet FluidSolver::Geometry::make_facet(const Mesh& mesh,
                                                               const BoundaryGroup& bg,
                                                               std::size_t f, bool axisymmetric) {
  const int D = mesh.dim(), NB = D + 1;
  const auto& qpts = facet_points(D);
  Facet fc;
  fc.cell = bg.facet_cell[f];
  const Index* cn = mesh.cell(fc.cell);
  for (int j = 0; j < D; ++j) {
    const Index node = bg.facet_nodes[f * D + j];
    int loc = -1;
    for (int a = 0; a < NB; ++a)
      if (cn[a] == node) loc = a;
    if (loc < 0) throw std::logic_error("fluid: boundary facet not on its cell");
    fc.local[j] = loc;
  }
  fc.normal = bg.facet_normal[f];
  fc.measure = bg.facet_measure[f];
  fc.h_n = D * mesh.cell_volume(fc.cell) / fc.measure;
  for (std::size_t q = 0; q < qpts.size(); ++q) {
    Vec3 x = Vec3::Zero();
    for (int j = 0; j < D; ++j) x += qpts[q][j] * mesh.node(bg.facet_nodes[f * D + j]);
    fc.qp[q] = x;
  }
  fc.axisymmetric = axisymmetric;
  return fc;
}

/// The facets of each cell of this rank (CSR over the slots), so that the assembly adds them
/// to the cell's element system.
void FluidSolver::Geometry::index_cell_facets() {
  std::vector<Index> count(my_cells.size() + 1, 0);
  for (const auto& grp : groups)
    for (const auto& f : grp.facets) ++count[my_cell_slot[f.cell] + 1];
  for (std::size_t s = 0; s < my_cells.size(); ++s) count[s + 1] += count[s];
  cell_facet_off = count;
  cell_facets.resize(count.back());
  for (int gi = 0; gi < static_cast<int>(groups.size()); ++gi)
    for (std::size_t fi = 0; fi < groups[gi].facets.size(); ++fi)
      cell_facets[count[my_cell_slot[groups[gi].facets[fi].cell]]++] = {gi, static_cast<Index>(fi)};
}

// ---------------------------------------------------------------------------------------
// inputs
// ---------------------------------------------------------------------------------------
void FluidSolver::set_porosity(const std::vector<double>& phi, const std::vector<double>& phi_old) {
  const std::size_t n = mesh_.n_nodes();
  if (!phi.empty() && phi.size() != n) throw std::invalid_argument("fluid: porosity size");
  if (!phi_old.empty() && phi_old.size() != n)
    throw std::invalid_argument("fluid: porosity_old size");
  phi_ = phi.empty() ? std::vector<double>(n, 1.0) : phi;
  phi_n_ = phi_old.empty() ? phi_ : phi_old;
  if (axisymmetric_)
    for (std::size_t i = 0; i < n; ++i)
      if (phi_[i] != 1.0 || phi_n_[i] != 1.0)
        throw std::invalid_argument("fluid: the axisymmetric geometry has phi = 1 (no grains)");
}

void FluidSolver::set_volume_force(const std::vector<Vec3>& f) {
  if (!f.empty() && f.size() != mesh_.n_nodes()) throw std::invalid_argument("fluid: force size");
  force_ = f.empty() ? std::vector<Vec3>(mesh_.n_nodes(), Vec3::Zero()) : f;
}

void FluidSolver::set_drag_coefficient(const std::vector<double>& gamma) {
  if (!gamma.empty() && gamma.size() != mesh_.n_nodes())
    throw std::invalid_argument("fluid: drag coefficient size");
  gamma_ = gamma.empty() ? std::vector<double>(mesh_.n_nodes(), 0.0) : gamma;
  if (axisymmetric_)
    for (double g : gamma_)
      if (g != 0.0)
        throw std::invalid_argument("fluid: the axisymmetric geometry has no drag (no grains)");
}

void FluidSolver::set_coupling(const CouplingFields& f) {
  set_porosity(f.porosity, f.porosity_old);
  set_volume_force(f.volume_force);
  set_drag_coefficient(f.drag_coefficient);
}

void FluidSolver::set_state(const std::vector<Vec3>& u, const std::vector<double>& p) {
  for (std::size_t i = 0; i < mesh_.n_nodes(); ++i) {
    for (int k = 0; k < dim_; ++k) x_[i * bs_ + k] = u.empty() ? 0.0 : u[i][k];
    x_[i * bs_ + dim_] = p.empty() ? 0.0 : p[i];
  }
  for (Index a : axis_nodes_) x_[static_cast<std::size_t>(a) * bs_ + 1] = 0.0;  // u_r = 0
  x_n_ = x_nm1_ = x_;
}

// ---------------------------------------------------------------------------------------
// assembly
// ---------------------------------------------------------------------------------------
void FluidSolver::prepare_time_level(double dt, bool bdf2) {
  const std::size_t n = mesh_.n_nodes();
  const int D = dim_;
  if (dt <= 0.0) {  // steady
    level_ = {0.0, 0.0};
    std::fill(hist_.begin(), hist_.end(), 0.0);
    std::fill(phidot_.begin(), phidot_.end(), 0.0);
    return;
  }
  level_.inv_dt = 1.0 / dt;
  level_.alpha = bdf2 ? 1.5 / dt : 1.0 / dt;
  for (std::size_t i = 0; i < n; ++i) {
    phidot_[i] = (phi_[i] - phi_n_[i]) / dt;
    for (int k = 0; k < D; ++k) {
      const double un = x_n_[i * bs_ + k], unm1 = x_nm1_[i * bs_ + k];
      hist_[i * D + k] = bdf2 ? (4.0 * un - unm1) / (2.0 * dt) : un / dt;
    }
  }
}

/// One assembly of the residual R(u, p) of the weak form of vans_kernels.h at the current
/// state and time level (and, if `jacobian`, of J = ∂R/∂(u, p)), cell by cell over this
/// rank's cells K:
///   cell_terms   the integrals over K: Galerkin momentum and continuity with the coupling
///                terms (drag ∫ γ u/φ·w, force ∫ f·w, ∫ q ∂φ/∂t), SUPG, PSPG and LSIC;
///   facet_terms  the integrals over K's boundary facets, by kind: Nitsche wall and inflow,
///                slip, pressure outlet; added to K's element system;
///   scatter      K's element system into the PETSc residual and matrix, once, at the
///                block positions computed with the geometry;
/// then PetscSystem::end pins the closed domain's pressure dof and returns ‖R‖₂.
/// Everything per cell is inlined into run(), and run() into assemble(); the kernels are
/// vans_kernels.cpp's. What the kernels see (Scratch) is apart from this object, which does
/// not escape, so that its members stay in registers across the kernel calls (members of
/// this object, they cost 3 % of the quadrature path's time, and more in some code layouts).
template <int D>
class FluidSolver::Assembly {
 public:
  Assembly(FluidSolver& solver, bool jacobian)
      : s_(solver),
        mesh_(solver.mesh_),
        g_(*solver.geo_),
        cgeo_(g_.cells<D>()),
        sys_(*solver.sys_),
        jacobian_(jacobian),
        blocked_(sys_.blocked()),
        uniform_allowed_(!(solver.problem_.momentum_source || solver.problem_.mass_source) &&
                         !solver.axisymmetric_),
        axisymmetric_(solver.axisymmetric_),
        nu_t_(solver.nu_t_.empty() ? nullptr : solver.nu_t_.data()),
        nq_(facet_points(D).size()),
        row_zeroed_(solver.row_zeroed_) {
    // The value array is zeroed block row by block row, when a cell first adds into it
    // (instead of one pass over the whole array before: the row is then written while in
    // cache).
    sys_.begin(jacobian_, false);
    if (jacobian_) row_zeroed_.assign(mesh_.n_nodes(), 0);
    vals_ = sys_.values();
    res_ = sys_.residual();
  }

  [[gnu::always_inline]] double run() {
    Scratch w;
    w.kp = kernel_params(s_);
    for (std::size_t s = 0; s < g_.my_cells.size(); ++s) {
      const Index c = g_.my_cells[s];
      const Index* cn = mesh_.cell(c);
      prefetch_rows(s + 1);
      if (nu_t_) w.kp.mu = effective_viscosity(cn);
      const bool uniform = cell_terms(c, cn, w);
      if (g_.cell_facet_off[s + 1] > g_.cell_facet_off[s]) facet_terms(c, s, uniform, w);
      scatter(cn, static_cast<Index>(s), w.eb);
    }
    if (jacobian_) zero_rows_not_added_to();
    return sys_.end(jacobian_, s_.pinned_);
  }

 private:
  static constexpr int NB = D + 1, BS = D + 1;

  /// What the kernels read and write: their parameters, the gathered cell data, the element
  /// systems (eb: the cell's, in the interlaced order), the facet condition.
  struct Scratch {
    KernelParams kp;
    CellData<D> cd;
    ElemSystem<D> E;
    UniformCellState<D> us;
    ElemBlock<D> eb, ef;
    FacetCondition fc;
  };

  /// ρ, μ, g, the BDF coefficient α and 1/Δt of the level, its time t, the stabilisation and
  /// the analytic sources s_u, s_m.
  static KernelParams kernel_params(const FluidSolver& s) {
    const auto& props = s.problem_.properties;
    KernelParams kp;
    kp.rho = props.density;
    kp.mu = props.viscosity;
    kp.gravity = props.gravity;
    kp.alpha = s.level_.alpha;
    kp.inv_dt = s.level_.inv_dt;
    kp.time = s.time_;
    kp.stab = s.problem_.stabilisation;
    if (s.problem_.momentum_source) kp.momentum_source = &s.problem_.momentum_source;
    if (s.problem_.mass_source) kp.mass_source = &s.problem_.mass_source;
    return kp;
  }

  /// μ_eff = μ + ρ ν̄_T on the cell of nodes cn (ν̄_T the mean of its nodal values)
  double effective_viscosity(const Index* cn) const {
    double s = 0.0;
    for (int a = 0; a < NB; ++a) s += nu_t_[cn[a]];
    return mu0_ + rho_ * s / NB;
  }

  // ---- cell terms ----
  /// The cell terms of cell c into w.eb. Cells with uniform φ and γ = 0 at their nodes take
  /// cell_kernel_uniform (closed-form integrals) when there is no analytic source; the others
  /// the quadrature kernel cell_kernel. Returns true for the uniform kernel.
  bool cell_terms(Index c, const Index* cn, Scratch& w) const {
    if constexpr (D == 2)
      if (axisymmetric_) {
        gather_cell(c, w.cd);
        cell_kernel_axisymmetric(w.cd, w.kp, w.eb, jacobian_);
        return false;
      }
    if (uniform_allowed_ && gather_uniform(cn, w.us)) {
      cell_kernel_uniform<D>(cgeo_[c], w.us, w.kp, w.eb, jacobian_);
      return true;
    }
    gather_cell(c, w.cd);
    cell_kernel<D>(w.cd, w.kp, w.E, jacobian_);
    interlace<D>(w.E, w.eb, jacobian_);
    return false;
  }

  /// cd := cell c for cell_kernel: ∇N_a, |K|, h, and at its nodes the state u, p, the BDF
  /// history b, the coupling fields φ, ∂φ/∂t, f, γ, and x (sources).
  void gather_cell(Index c, CellData<D>& cd) const {
    const Index* cn = mesh_.cell(c);
    const double* gr = cgeo_[c].grad;
    for (int a = 0; a < NB; ++a) {
      const Index n = cn[a];
      const double* xs = &s_.x_[static_cast<std::size_t>(n) * BS];
      for (int i = 0; i < D; ++i) {
        cd.grad(i, a) = gr[a * D + i];
        cd.u(i, a) = xs[i];
        cd.hist(i, a) = s_.hist_[static_cast<std::size_t>(n) * D + i];
        cd.f(i, a) = s_.force_[n][i];
      }
      cd.p[a] = xs[D];
      cd.phi[a] = s_.phi_[n];
      cd.phidot[a] = s_.phidot_[n];
      cd.gamma[a] = s_.gamma_[n];
      cd.x[a] = mesh_.node(n);
    }
    cd.volume = cgeo_[c].volume;
    cd.h = cgeo_[c].h;
  }

  /// us := the state of the cell of nodes cn for cell_kernel_uniform (u, p, b, f, ∂φ/∂t and
  /// the one φ); false if φ is not uniform or γ ≠ 0 on it.
  bool gather_uniform(const Index* cn, UniformCellState<D>& us) const {
    const double phi0 = s_.phi_[cn[0]];
    for (int a = 0; a < NB; ++a)
      if (s_.phi_[cn[a]] != phi0 || s_.gamma_[cn[a]] != 0.0) return false;
    us.phi = phi0;
    for (int a = 0; a < NB; ++a) {
      const std::size_t n = static_cast<std::size_t>(cn[a]);
      const double* xs = &s_.x_[n * BS];
      const double* hs = &s_.hist_[n * D];
      const Vec3& f = s_.force_[n];
      for (int i = 0; i < D; ++i) {
        us.u[a][i] = xs[i];
        us.hist[a][i] = hs[i];
        us.f[a][i] = f[i];
      }
      us.p[a] = xs[D];
      us.phidot[a] = s_.phidot_[n];
    }
    return true;
  }

  // ---- facet terms ----
  /// Adds the facet terms of cell c (slot s) to w.eb, before the scatter (the matrix blocks
  /// are then written once, while in cache). `uniform`: the cell took cell_kernel_uniform
  /// (w.us holds it, φ is uniform on it), so do its facets, with facet_kernel_uniform
  /// straight into w.eb; else facet_kernel on w.cd, interlaced, then added.
  void facet_terms(Index c, std::size_t s, bool uniform, Scratch& w) const {
    const Index k0 = g_.cell_facet_off[s], k1 = g_.cell_facet_off[s + 1];
    if (uniform) {
      for (Index k = k0; k < k1; ++k) {
        const Geometry::Facet& f = facet(k);
        facet_condition(group(k), f, w.fc);
        facet_kernel_uniform<D>(cgeo_[c], w.us, f.data<D>(), w.fc, w.kp, w.eb, jacobian_);
      }
      return;
    }
    w.E.zero(jacobian_);
    for (Index k = k0; k < k1; ++k) {
      const Geometry::Facet& f = facet(k);
      facet_condition(group(k), f, w.fc);
      facet_kernel<D>(w.cd, f.data<D>(), w.fc, w.kp, w.E, jacobian_);
    }
    interlace<D>(w.E, w.ef, jacobian_);
    for (int l = 0; l < NB * BS; ++l) w.eb.r[l] += w.ef.r[l];
    if (jacobian_)
      for (int l = 0; l < NB * BS * NB * BS; ++l) w.eb.K[l] += w.ef.K[l];
  }
  const Geometry::Group& group(Index k) const { return g_.groups[g_.cell_facets[k].first]; }
  const Geometry::Facet& facet(Index k) const { return group(k).facets[g_.cell_facets[k].second]; }

  /// What facet f of group grp imposes at the current time: the Nitsche coefficients C_t,
  /// C_n, n, h_n, and at the facet's quadrature points the wall velocity v_w, the inflow's
  /// u_Γ or the outlet's p_ref (a slip facet imposes u·n = 0 only).
  void facet_condition(const Geometry::Group& grp, const Geometry::Facet& f,
                       FacetCondition& fc) const {
    const BoundaryCondition& bc = *grp.bc;
    const double t = s_.time_;
    fc.kind = bc.kind;
    const NitscheCoefficients nc = nitsche_coefficients(bc);
    fc.c_t = nc.tangential;
    fc.c_n = nc.normal;
    fc.symmetric = bc.symmetric;
    fc.normal = f.normal;
    fc.h_n = f.h_n;
    switch (bc.kind) {
      case BoundaryKind::wall:
        for (std::size_t q = 0; q < nq_; ++q) fc.value[q] = eval3(bc.wall_velocity, f.qp[q], t);
        break;
      case BoundaryKind::inflow:
        for (std::size_t q = 0; q < nq_; ++q)
          fc.value[q] = inflow_velocity(bc, f.qp[q], f.normal, t);
        break;
      case BoundaryKind::pressure:
        for (std::size_t q = 0; q < nq_; ++q) {
          const Vec3& x = f.qp[q];
          fc.p_ref[q] = bc.pressure(x[0], x[1], x[2], t);
        }
        break;
      case BoundaryKind::slip:
        break;
    }
  }

  // ---- into the PETSc system ----
  /// Adds eb into the residual and (with the Jacobian) the matrix, at the precomputed
  /// positions of the cell of nodes cn (slot).
  void scatter(const Index* cn, Index slot, const ElemBlock<D>& eb) const {
    for (int a = 0; a < NB; ++a) {
      double* r = res_ + static_cast<std::size_t>(cn[a]) * BS;
      for (int i = 0; i < BS; ++i) r[i] += eb.r[a * BS + i];
    }
    if (!jacobian_) return;
    for (int a = 0; a < NB; ++a)
      if (!row_zeroed_[cn[a]]) {
        sys_.zero_block_row(cn[a]);
        row_zeroed_[cn[a]] = 1;
      }
    const std::int32_t* pos = &g_.pos[static_cast<std::size_t>(slot) * NB * NB];
    if (blocked_)
      scatter_blocks(pos, eb);
    else
      scatter_rows(cn, pos, eb);
  }
  /// BAIJ: the value array's blocks have eb's layout (column-major).
  void scatter_blocks(const std::int32_t* pos, const ElemBlock<D>& eb) const {
    for (int a = 0; a < NB; ++a)
      for (int b = 0; b < NB; ++b) add_block<BS * BS>(vals_ + pos[a * NB + b], eb.block(a, b));
  }
  /// AIJ: BS row segments per block.
  void scatter_rows(const Index* cn, const std::int32_t* pos, const ElemBlock<D>& eb) const {
    for (int a = 0; a < NB; ++a) {
      const long stride = sys_.row_step(cn[a]);
      for (int b = 0; b < NB; ++b) {
        const double* src = eb.block(a, b);
        for (int i = 0; i < BS; ++i) {
          double* d = vals_ + pos[a * NB + b] + i * stride;
          for (int k = 0; k < BS; ++k) d[k] += src[k * BS + i];
        }
      }
    }
  }

  /// The matrix rows a cell adds into are mostly not in cache (the value array is far larger
  /// than the cache, and a cell's nodes lie hundreds of rows apart): prefetch the blocks of
  /// the cell of `slot` (BAIJ: BS² contiguous doubles; AIJ: BS row segments) while this
  /// cell's kernel runs.
  void prefetch_rows(std::size_t slot) const {
    if (!jacobian_ || slot >= g_.my_cells.size()) return;
    const std::int32_t* pos = &g_.pos[slot * NB * NB];
    if (blocked_) {  // a block spans 2-3 cache lines (PETSc aligns its array to 16 B only)
      for (int ab = 0; ab < NB * NB; ++ab) {
        const double* blk = vals_ + pos[ab];
        for (int l = 0; l < BS * BS; l += 8) __builtin_prefetch(blk + l, 1, 3);
        __builtin_prefetch(blk + BS * BS - 1, 1, 3);
      }
      return;
    }
    const Index* cn = mesh_.cell(g_.my_cells[slot]);
    for (int a = 0; a < NB; ++a) {
      const long stride = sys_.row_step(cn[a]);
      for (int b = 0; b < NB; ++b)
        for (int i = 0; i < BS; ++i) __builtin_prefetch(vals_ + pos[a * NB + b] + i * stride, 1, 3);
    }
  }

  /// Zeroes the block rows no cell of this rank added into (other ranks' rows, lone nodes).
  void zero_rows_not_added_to() const {
    for (Index i = 0; i < static_cast<Index>(row_zeroed_.size()); ++i)
      if (!row_zeroed_[i]) sys_.zero_block_row(i);
  }

  const FluidSolver& s_;
  const Mesh& mesh_;
  const Geometry& g_;
  const std::vector<CellGeometry<D>>& cgeo_;
  PetscSystem& sys_;
  const bool jacobian_, blocked_;
  const bool uniform_allowed_;
  const bool axisymmetric_;  ///< cell_kernel_axisymmetric on every cell
  const double* nu_t_;       ///< nodal ν_T, nullptr: laminar
  const double mu0_ = s_.problem_.properties.viscosity, rho_ = s_.problem_.properties.density;
  const std::size_t nq_;           ///< facet quadrature points
  std::vector<char>& row_zeroed_;  ///< matrix block rows zeroed yet
  double* vals_ = nullptr;         ///< the matrix's value array
  double* res_ = nullptr;          ///< the residual array
};

double FluidSolver::assemble(bool jacobian) {
  const auto t0 = Clock::now();
  const double norm =
      dim_ == 2 ? Assembly<2>(*this, jacobian).run() : Assembly<3>(*this, jacobian).run();
  assembly_seconds_ += seconds_since(t0);
  ++n_assemblies_;
  return norm;
}

// ---------------------------------------------------------------------------------------
// Newton and time stepping
// ---------------------------------------------------------------------------------------
bool FluidSolver::newton(StepReport& rep) {
  const NewtonOptions& opt = problem_.newton;
  double norm = assemble(true);
  rep.residual0 = norm;
  rep.residual = norm;
  const double tol = std::max(opt.atol, opt.rtol * norm);
  std::vector<double> dx, x0;
  for (int it = 0; it < std::max(1, opt.max_iterations); ++it) {
    if (!opt.one_step && norm <= tol) return true;
    if (!std::isfinite(norm)) return false;
    const auto t0 = Clock::now();
    LinearSolveResult ls = sys_->solve(dx);
    rep.solve_seconds += seconds_since(t0);
    rep.ksp_iterations += ls.iterations;
    ++rep.newton_iterations;
    NewtonRecord rec{n_steps_, it, norm, ls.iterations, 1.0};
    if (!ls.converged) {
      history_.push_back(rec);
      return false;
    }
    x0 = x_;
    for (std::size_t i = 0; i < x_.size(); ++i) x_[i] -= dx[i];
    if (opt.one_step) {
      history_.push_back(rec);
      for (double v : x_)
        if (!std::isfinite(v)) return false;
      return true;
    }
    double lambda = 1.0;
    double trial = assemble(true);
    while (opt.line_search && !(trial < (1.0 - 1e-4 * lambda) * norm) && lambda > 1.0 / 64) {
      lambda *= 0.5;
      for (std::size_t i = 0; i < x_.size(); ++i) x_[i] = x0[i] - lambda * dx[i];
      trial = assemble(false);
    }
    if (lambda < 1.0) trial = assemble(true);
    rec.line_search = lambda;
    history_.push_back(rec);
    norm = trial;
    rep.residual = norm;
  }
  return !opt.one_step && norm <= tol;
}

bool FluidSolver::advance(double dt, int depth, StepReport& rep) {
  const bool bdf2 = problem_.scheme == TimeScheme::bdf2 && n_steps_ > 0 && depth == 0 &&
                    std::abs(dt - dt_prev_) <= 1e-12 * dt;
  const double t_start = time_;
  const std::vector<double> x_start = x_;
  time_ = t_start + dt;
  prepare_time_level(dt, bdf2);
  const bool ok = newton(rep);
  if (ok) {
    x_nm1_ = x_n_;
    x_n_ = x_;
    dt_prev_ = dt;
    return true;
  }
  x_ = x_start;
  time_ = t_start;
  if (depth >= problem_.newton.max_step_reductions) return false;
  rep.step_reductions = std::max(rep.step_reductions, depth + 1);
  // two half steps, φ interpolated linearly between φⁿ and φⁿ⁺¹
  const std::vector<double> phi_end = phi_, phi_start = phi_n_;
  std::vector<double> phi_mid(phi_end.size());
  for (std::size_t i = 0; i < phi_mid.size(); ++i) phi_mid[i] = 0.5 * (phi_start[i] + phi_end[i]);
  phi_n_ = phi_start;
  phi_ = phi_mid;
  dt_prev_ = 0.0;
  bool ok2 = advance(0.5 * dt, depth + 1, rep);
  if (ok2) {
    phi_n_ = phi_mid;
    phi_ = phi_end;
    ok2 = advance(0.5 * dt, depth + 1, rep);
  }
  phi_n_ = phi_start;
  phi_ = phi_end;
  return ok2;
}

StepReport FluidSolver::step(double dt) {
  if (!(dt > 0.0)) throw std::invalid_argument("fluid: step needs dt > 0");
  StepReport rep;
  const double a0 = assembly_seconds_;
  if (problem_.turbulence == Turbulence::uniform && !problem_.eddy_viscosity.is_constant())
    set_uniform_eddy_viscosity(time_ + dt);  // ν_T at the new time level
  rep.converged = advance(dt, 0, rep);
  rep.assembly_seconds = assembly_seconds_ - a0;
  if (!rep.converged)
    throw RunError("fluid: Newton/linear solve failed at t = " + std::to_string(time_) +
                   " even after " + std::to_string(problem_.newton.max_step_reductions) +
                   " step reductions (residual " + std::to_string(rep.residual) + ")");
  if (closed_) shift_mean_pressure();
  // the new level becomes the old one for ∂φ/∂t (until the caller sets new fields)
  phi_n_ = phi_;
  ++n_steps_;
  return rep;
}

StepReport FluidSolver::solve_steady() {
  StepReport rep;
  const double a0 = assembly_seconds_;
  prepare_time_level(0.0, false);
  NewtonOptions saved = problem_.newton;
  problem_.newton.one_step = false;
  problem_.newton.max_iterations = std::max(saved.max_iterations, 25);
  rep.converged = newton(rep);
  problem_.newton = saved;
  rep.assembly_seconds = assembly_seconds_ - a0;
  if (closed_) shift_mean_pressure();
  x_n_ = x_nm1_ = x_;
  return rep;
}

void FluidSolver::shift_mean_pressure() {
  const auto& V = mesh_.nodal_volume();
  double sp = 0.0, sv = 0.0;
  for (std::size_t i = 0; i < V.size(); ++i) {
    sp += V[i] * x_[i * bs_ + dim_];
    sv += V[i];
  }
  const double mean = sp / sv;
  for (std::size_t i = 0; i < V.size(); ++i) x_[i * bs_ + dim_] -= mean;
  for (std::size_t i = 0; i < V.size(); ++i) x_n_[i * bs_ + dim_] = x_[i * bs_ + dim_];
}

std::vector<double> FluidSolver::residual(double dt) {
  prepare_time_level(dt, false);
  assemble(true);
  return sys_->gathered_residual();
}

std::vector<double> FluidSolver::jacobian_times(const std::vector<double>& v) {
  return sys_->multiply(v);
}

// ---------------------------------------------------------------------------------------
// outputs
// ---------------------------------------------------------------------------------------
Vec3 FluidSolver::velocity(Index node) const {
  Vec3 u = Vec3::Zero();
  for (int k = 0; k < dim_; ++k) u[k] = x_[static_cast<std::size_t>(node) * bs_ + k];
  return u;
}

double FluidSolver::pressure(Index node) const {
  return x_[static_cast<std::size_t>(node) * bs_ + dim_];
}

std::vector<Vec3> FluidSolver::velocities() const {
  std::vector<Vec3> u(mesh_.n_nodes());
  for (std::size_t i = 0; i < u.size(); ++i) u[i] = velocity(static_cast<Index>(i));
  return u;
}

std::vector<double> FluidSolver::pressures() const {
  std::vector<double> p(mesh_.n_nodes());
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = pressure(static_cast<Index>(i));
  return p;
}

PointSample FluidSolver::sample(Index cell, const std::array<double, 4>& bary) const {
  PointSample s;
  s.phi = 0.0;
  const Index* cn = mesh_.cell(cell);
  const double* gr = geo_->grad(cell, dim_);
  for (int a = 0; a <= dim_; ++a) {
    const double l = bary[a];
    s.u += l * velocity(cn[a]);
    const double p = pressure(cn[a]);
    s.p += l * p;
    s.phi += l * phi_[cn[a]];
    for (int i = 0; i < dim_; ++i) s.grad_p[i] += p * gr[a * dim_ + i];
  }
  return s;
}

template <int D>
void FluidSolver::fluxes_impl(std::vector<BoundaryFlux>& out) const {
  constexpr int NB = D + 1;
  const Geometry& g = *geo_;
  const auto& qw = facet_weights(D);
  const auto& qpts = facet_points(D);
  for (const auto& grp : g.groups) {
    BoundaryFlux bf;
    bf.group = grp.bc->group;
    for (const auto& f : grp.facets) {
      CellData<D> cd;
      const Index* cn = mesh_.cell(f.cell);
      const double* gr = g.cells<D>()[f.cell].grad;
      for (int a = 0; a < NB; ++a) {
        for (int i = 0; i < D; ++i) {
          cd.grad(i, a) = gr[a * D + i];
          cd.u(i, a) = x_[static_cast<std::size_t>(cn[a]) * bs_ + i];
        }
        cd.p[a] = x_[static_cast<std::size_t>(cn[a]) * bs_ + D];
        cd.phi[a] = phi_[cn[a]];
      }
      Vec3 force;
      double vflux = 0.0;
      // (r-weighted on an axisymmetric facet; μ_eff of the cell with an eddy viscosity)
      facet_traction<D>(cd, f.data<D>(), f.normal, cell_viscosity(f.cell), force, vflux);
      bf.force += force;
      bf.velocity_flux += vflux;
      double rmean = 1.0;  // ∫_F r / |F| (axisymmetric)
      if (axisymmetric_) {
        rmean = 0.0;
        for (std::size_t q = 0; q < qpts.size(); ++q) rmean += qw[q] * f.qp[q][1];
      }
      bf.area += f.measure * rmean;
      const BoundaryCondition& bc = *grp.bc;
      if (bc.kind == BoundaryKind::pressure) bf.flux += vflux;
      if (bc.kind == BoundaryKind::inflow)
        for (std::size_t q = 0; q < qpts.size(); ++q) {
          const Vec3& x = f.qp[q];
          Vec3 ug;  // the imposed normal flux only (the tangential part carries none)
          if (bc.velocity_function)
            ug = bc.velocity_function(x, time_);
          else
            ug = -inflow_normal_speed(bc, x, time_) * f.normal;
          bf.flux += qw[q] * f.measure * (axisymmetric_ ? x[1] : 1.0) * ug.dot(f.normal);
        }
    }
    if (axisymmetric_) {  // the full revolution: 2π ∫ r dΓ; the net radial force is zero
      bf.flux *= 2.0 * M_PI;
      bf.velocity_flux *= 2.0 * M_PI;
      bf.area *= 2.0 * M_PI;
      bf.force = Vec3(2.0 * M_PI * bf.force[0], 0.0, 0.0);
    }
    out.push_back(bf);
  }
}

std::vector<BoundaryFlux> FluidSolver::boundary_fluxes() const {
  std::vector<BoundaryFlux> out;
  if (dim_ == 2)
    fluxes_impl<2>(out);
  else
    fluxes_impl<3>(out);
  std::vector<double> buf;
  for (const auto& b : out)
    buf.insert(buf.end(), {b.flux, b.velocity_flux, b.area, b.force[0], b.force[1], b.force[2]});
  MPI_Allreduce(MPI_IN_PLACE, buf.data(), static_cast<int>(buf.size()), MPI_DOUBLE, MPI_SUM, comm_);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].flux = buf[6 * i];
    out[i].velocity_flux = buf[6 * i + 1];
    out[i].area = buf[6 * i + 2];
    out[i].force = Vec3(buf[6 * i + 3], buf[6 * i + 4], buf[6 * i + 5]);
  }
  return out;
}

double FluidSolver::mass_balance() const {
  double s = 0.0;
  const auto& V = mesh_.nodal_volume();
  for (std::size_t i = 0; i < V.size(); ++i) s += V[i] * phidot_[i];  // exact for P1 φ̇
  for (const auto& b : boundary_fluxes()) s += b.flux;
  return s;
}

double FluidSolver::divergence_l2() const {
  double s = 0.0;
  const int NB = dim_ + 1;
  if (axisymmetric_) {  // ∇·u = ∂_x u_x + ∂_r u_r + u_r/r, norm with the weight 2π r
    const auto rule = simplex_rule(2, 4);
    for (Index c : geo_->my_cells) {
      const Index* cn = mesh_.cell(c);
      const double* gr = geo_->grad(c, 2);
      double div2 = 0.0;
      for (int a = 0; a < NB; ++a)
        for (int i = 0; i < 2; ++i)
          div2 += x_[static_cast<std::size_t>(cn[a]) * bs_ + i] * gr[a * 2 + i];
      for (const auto& q : rule) {
        double r = 0.0, ur = 0.0;
        for (int a = 0; a < NB; ++a) {
          r += q.bary[a] * mesh_.node(cn[a])[1];
          ur += q.bary[a] * x_[static_cast<std::size_t>(cn[a]) * bs_ + 1];
        }
        const double div = div2 + ur / r;
        s += 2.0 * M_PI * r * q.weight * geo_->volume(c, 2) * div * div;
      }
    }
    MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPI_DOUBLE, MPI_SUM, comm_);
    return std::sqrt(s);
  }
  for (Index c : geo_->my_cells) {
    const Index* cn = mesh_.cell(c);
    const double* gr = geo_->grad(c, dim_);
    double div = 0.0, pd = 0.0;
    for (int a = 0; a < NB; ++a) {
      for (int i = 0; i < dim_; ++i)
        div += x_[static_cast<std::size_t>(cn[a]) * bs_ + i] * gr[a * dim_ + i];
      pd += phidot_[cn[a]] / NB;
    }
    s += geo_->volume(c, dim_) * (div + pd) * (div + pd);
  }
  MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return std::sqrt(s);
}

long FluidSolver::n_dofs() const {
  return sys_->n_dofs();
}
std::string FluidSolver::solver_description() const {
  return sys_->solver_description();
}

}  // namespace sortflow::fluid
