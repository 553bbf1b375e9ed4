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
}  // namespace

struct FluidSolver::Geometry {
  /// per cell, computed once per mesh: ∇N_a, |K|, h (one of the two is used, by dimension)
  std::vector<CellGeometry<2>> cells2;
  std::vector<CellGeometry<3>> cells3;
  std::vector<Index> my_cells;      ///< cells assembled on this rank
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
  build_geometry();

  bool has_pressure = false;
  for (const auto& bc : problem_.boundaries) has_pressure |= bc.kind == BoundaryKind::pressure;
  using MP = FluidProblem::MeanPressure;
  closed_ = problem_.mean_pressure == MP::on ||
            (problem_.mean_pressure == MP::automatic && !has_pressure);
  if (closed_) pinned_.push_back(static_cast<long>(0) * bs_ + dim_);
}

FluidSolver::~FluidSolver() = default;

void FluidSolver::build_geometry() {
  geo_ = std::make_unique<Geometry>();
  Geometry& g = *geo_;
  const int D = dim_, NB = D + 1;
  const std::size_t nc = mesh_.n_cells();
  if (D == 2)
    g.cells2.resize(nc);
  else
    g.cells3.resize(nc);
  g.my_cell_slot.assign(nc, -1);
  std::vector<char> touched(mesh_.n_nodes(), 0);
  for (std::size_t c = 0; c < nc; ++c) {
    const Index* cn = mesh_.cell(static_cast<Index>(c));
    Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
    for (int a = 1; a < NB; ++a)
      J.col(a - 1).head(D) = (mesh_.node(cn[a]) - mesh_.node(cn[0])).head(D);
    Eigen::MatrixXd Jd = J.topLeftCorner(D, D);
    Eigen::MatrixXd Gt = Jd.inverse().transpose();  // columns: ∇N_1..∇N_D
    double* gr = D == 2 ? g.cells2[c].grad : g.cells3[c].grad;
    for (int i = 0; i < D; ++i) {
      double s = 0.0;
      for (int a = 1; a < NB; ++a) {
        gr[a * D + i] = Gt(i, a - 1);
        s += Gt(i, a - 1);
      }
      gr[i] = -s;
    }
    const double vol = mesh_.cell_volume(static_cast<Index>(c));
    const double h = problem_.stabilisation.element_size == ElementSize::longest_edge
                         ? mesh_.cell_diameter(static_cast<Index>(c))
                         : (D == 2 ? std::sqrt(4.0 * vol / M_PI) : std::cbrt(6.0 * vol / M_PI));
    if (D == 2) {
      g.cells2[c].volume = vol;
      g.cells2[c].h = h;
    } else {
      g.cells3[c].volume = vol;
      g.cells3[c].h = h;
    }
    Index lowest = cn[0];
    for (int a = 1; a < NB; ++a) lowest = std::min(lowest, cn[a]);
    if (sys_->owner(lowest) != sys_->rank()) continue;
    g.my_cells.push_back(static_cast<Index>(c));
  }
  if (sys_->n_nonzeros() > std::numeric_limits<std::int32_t>::max())
    throw std::runtime_error("fluid: more than 2^31 matrix entries on one rank; use more ranks");
  g.pos.reserve(g.my_cells.size() * NB * NB);
  for (std::size_t s = 0; s < g.my_cells.size(); ++s) {
    const Index c = g.my_cells[s];
    const Index* cn = mesh_.cell(c);
    g.my_cell_slot[c] = static_cast<Index>(s);
    for (int a = 0; a < NB; ++a) {
      touched[cn[a]] = 1;
      for (int b = 0; b < NB; ++b)
        g.pos.push_back(static_cast<std::int32_t>(sys_->block_offset(cn[a], cn[b])));
    }
  }
  sys_->set_touched_rows(touched);

  const auto& qpts = facet_points(D);
  for (const auto& bc : problem_.boundaries) {
    Geometry::Group grp;
    grp.bc = &bc;
    const BoundaryGroup* bg = mesh_.boundary(bc.group);
    for (std::size_t f = 0; f < bg->n_facets(); ++f) {
      Geometry::Facet fc;
      fc.cell = bg->facet_cell[f];
      if (g.my_cell_slot[fc.cell] < 0) continue;
      const Index* cn = mesh_.cell(fc.cell);
      for (int j = 0; j < D; ++j) {
        const Index node = bg->facet_nodes[f * D + j];
        int loc = -1;
        for (int a = 0; a < NB; ++a)
          if (cn[a] == node) loc = a;
        if (loc < 0) throw std::logic_error("fluid: boundary facet not on its cell");
        fc.local[j] = loc;
      }
      fc.normal = bg->facet_normal[f];
      fc.measure = bg->facet_measure[f];
      fc.h_n = D * mesh_.cell_volume(fc.cell) / fc.measure;
      for (std::size_t q = 0; q < qpts.size(); ++q) {
        Vec3 x = Vec3::Zero();
        for (int j = 0; j < D; ++j) x += qpts[q][j] * mesh_.node(bg->facet_nodes[f * D + j]);
        fc.qp[q] = x;
      }
      grp.facets.push_back(fc);
    }
    // in the order of their cells, so that the assembly (cell by cell) reads each group's
    // facets front to back instead of at random (a cache miss per facet otherwise)
    std::stable_sort(grp.facets.begin(), grp.facets.end(),
                     [&g](const Geometry::Facet& x, const Geometry::Facet& y) {
                       return g.my_cell_slot[x.cell] < g.my_cell_slot[y.cell];
                     });
    g.groups.push_back(std::move(grp));
  }
  // the facets of each cell, so that assembly adds them to the cell's element system
  std::vector<Index> count(g.my_cells.size() + 1, 0);
  for (const auto& grp : g.groups)
    for (const auto& f : grp.facets) ++count[g.my_cell_slot[f.cell] + 1];
  for (std::size_t s = 0; s < g.my_cells.size(); ++s) count[s + 1] += count[s];
  g.cell_facet_off = count;
  g.cell_facets.resize(count.back());
  for (int gi = 0; gi < static_cast<int>(g.groups.size()); ++gi)
    for (std::size_t fi = 0; fi < g.groups[gi].facets.size(); ++fi)
      g.cell_facets[count[g.my_cell_slot[g.groups[gi].facets[fi].cell]]++] = {
          gi, static_cast<Index>(fi)};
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
}

void FluidSolver::set_volume_force(const std::vector<Vec3>& f) {
  if (!f.empty() && f.size() != mesh_.n_nodes()) throw std::invalid_argument("fluid: force size");
  force_ = f.empty() ? std::vector<Vec3>(mesh_.n_nodes(), Vec3::Zero()) : f;
}

void FluidSolver::set_drag_coefficient(const std::vector<double>& gamma) {
  if (!gamma.empty() && gamma.size() != mesh_.n_nodes())
    throw std::invalid_argument("fluid: drag coefficient size");
  gamma_ = gamma.empty() ? std::vector<double>(mesh_.n_nodes(), 0.0) : gamma;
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

double FluidSolver::assemble(bool jacobian) {
  const auto t0 = Clock::now();
  const double norm = dim_ == 2 ? assemble_impl<2>(jacobian) : assemble_impl<3>(jacobian);
  assembly_seconds_ += seconds_since(t0);
  ++n_assemblies_;
  return norm;
}

template <int D>
double FluidSolver::assemble_impl(bool jacobian) {
  constexpr int NB = D + 1, BS = D + 1;
  const Geometry& g = *geo_;
  const std::vector<CellGeometry<D>>& cgeo = g.cells<D>();
  const auto& props = problem_.properties;
  KernelParams kp;
  kp.rho = props.density;
  kp.mu = props.viscosity;
  kp.gravity = props.gravity;
  kp.alpha = level_.alpha;
  kp.inv_dt = level_.inv_dt;
  kp.time = time_;
  kp.stab = problem_.stabilisation;
  if (problem_.momentum_source) kp.momentum_source = &problem_.momentum_source;
  if (problem_.mass_source) kp.mass_source = &problem_.mass_source;
  // Cells with uniform φ and γ = 0 at their nodes take cell_kernel_uniform when there is
  // no analytic source; the others the quadrature kernel.
  const bool uniform_allowed = !(kp.momentum_source || kp.mass_source);

  // The value array is zeroed block row by block row, when a cell first adds into it
  // (instead of one pass over the whole array before: the row is then written while in cache).
  sys_->begin(jacobian, false);
  std::vector<char>& row_zeroed = row_zeroed_;
  if (jacobian) row_zeroed.assign(mesh_.n_nodes(), 0);
  double* vals = sys_->values();
  double* res = sys_->residual();
  CellData<D> cd;
  ElemSystem<D> E;
  UniformCellState<D> us;
  ElemBlock<D> eb;

  auto gather = [&](Index c) {
    const Index* cn = mesh_.cell(c);
    const double* gr = cgeo[c].grad;
    for (int a = 0; a < NB; ++a) {
      const Index n = cn[a];
      const double* xs = &x_[static_cast<std::size_t>(n) * BS];
      for (int i = 0; i < D; ++i) {
        cd.grad(i, a) = gr[a * D + i];
        cd.u(i, a) = xs[i];
        cd.hist(i, a) = hist_[static_cast<std::size_t>(n) * D + i];
        cd.f(i, a) = force_[n][i];
      }
      cd.p[a] = xs[D];
      cd.phi[a] = phi_[n];
      cd.phidot[a] = phidot_[n];
      cd.gamma[a] = gamma_[n];
      cd.x[a] = mesh_.node(n);
    }
    cd.volume = cgeo[c].volume;
    cd.h = cgeo[c].h;
  };
  // the state of cell c for cell_kernel_uniform; false if φ is not uniform or γ ≠ 0 on it
  auto gather_uniform = [&](const Index* cn) {
    const double phi0 = phi_[cn[0]];
    for (int a = 0; a < NB; ++a)
      if (phi_[cn[a]] != phi0 || gamma_[cn[a]] != 0.0) return false;
    us.phi = phi0;
    for (int a = 0; a < NB; ++a) {
      const std::size_t n = static_cast<std::size_t>(cn[a]);
      const double* xs = &x_[n * BS];
      const double* hs = &hist_[n * D];
      const Vec3& f = force_[n];
      for (int i = 0; i < D; ++i) {
        us.u[a][i] = xs[i];
        us.hist[a][i] = hs[i];
        us.f[a][i] = f[i];
      }
      us.p[a] = xs[D];
      us.phidot[a] = phidot_[n];
    }
    return true;
  };
  // add eb into the residual and the matrix at the precomputed positions
  const bool blocked = sys_->blocked();
  auto scatter = [&](const Index* cn, Index slot) {
    for (int a = 0; a < NB; ++a) {
      double* r = res + static_cast<std::size_t>(cn[a]) * BS;
      for (int i = 0; i < BS; ++i) r[i] += eb.r[a * BS + i];
    }
    if (!jacobian) return;
    for (int a = 0; a < NB; ++a)
      if (!row_zeroed[cn[a]]) {
        sys_->zero_block_row(cn[a]);
        row_zeroed[cn[a]] = 1;
      }
    const std::int32_t* pos = &g.pos[static_cast<std::size_t>(slot) * NB * NB];
    if (blocked) {  // BAIJ: the value array's blocks have eb's layout (column-major)
      for (int a = 0; a < NB; ++a)
        for (int b = 0; b < NB; ++b) add_block<BS * BS>(vals + pos[a * NB + b], eb.block(a, b));
      return;
    }
    for (int a = 0; a < NB; ++a) {  // AIJ: BS row segments per block
      const long stride = sys_->row_step(cn[a]);
      for (int b = 0; b < NB; ++b) {
        const double* src = eb.block(a, b);
        for (int i = 0; i < BS; ++i) {
          double* d = vals + pos[a * NB + b] + i * stride;
          for (int k = 0; k < BS; ++k) d[k] += src[k * BS + i];
        }
      }
    }
  };

  // The matrix rows a cell adds into are mostly not in cache (the value array is far larger
  // than the cache, and a cell's nodes lie hundreds of rows apart): prefetch the next
  // cell's blocks (BAIJ: BS² contiguous doubles; AIJ: BS row segments) while this cell's
  // kernel runs.
  auto prefetch_rows = [&](std::size_t slot) {
    if (!jacobian || slot >= g.my_cells.size()) return;
    const std::int32_t* pos = &g.pos[slot * NB * NB];
    if (blocked) {  // a block spans 2-3 cache lines (PETSc aligns its array to 16 B only)
      for (int ab = 0; ab < NB * NB; ++ab) {
        const double* blk = vals + pos[ab];
        for (int l = 0; l < BS * BS; l += 8) __builtin_prefetch(blk + l, 1, 3);
        __builtin_prefetch(blk + BS * BS - 1, 1, 3);
      }
      return;
    }
    const Index* cn = mesh_.cell(g.my_cells[slot]);
    for (int a = 0; a < NB; ++a) {
      const long stride = sys_->row_step(cn[a]);
      for (int b = 0; b < NB; ++b)
        for (int i = 0; i < BS; ++i) __builtin_prefetch(vals + pos[a * NB + b] + i * stride, 1, 3);
    }
  };

  // The boundary facets of a cell are added to its element system before the scatter (the
  // matrix blocks are then written once, while in cache). facet_condition: what facet f of
  // group grp imposes at the current time.
  const auto& qpts = facet_points(D);
  auto facet_condition = [&](const Geometry::Group& grp, const Geometry::Facet& f,
                             FacetCondition& fc) {
    const BoundaryCondition& bc = *grp.bc;
    fc.kind = bc.kind;
    fc.c_t = bc.penalty;
    fc.c_n = bc.normal_penalty < 0 ? bc.penalty : bc.normal_penalty;
    fc.symmetric = bc.symmetric;
    fc.normal = f.normal;
    fc.h_n = f.h_n;
    for (std::size_t q = 0; q < qpts.size(); ++q) {
      const Vec3& x = f.qp[q];
      switch (bc.kind) {
        case BoundaryKind::wall:
          fc.value[q] = eval3(bc.wall_velocity, x, time_);
          break;
        case BoundaryKind::inflow:
          if (bc.velocity_function) {
            fc.value[q] = bc.velocity_function(x, time_);
          } else {
            const Vec3 vt = eval3(bc.tangential_velocity, x, time_);
            const Vec3& n = f.normal;
            const double un = bc.normal_velocity_table.empty()
                                  ? bc.normal_velocity(x[0], x[1], x[2], time_)
                                  : bc.normal_velocity_table(time_);
            fc.value[q] = -un * n + (vt - vt.dot(n) * n);
          }
          break;
        case BoundaryKind::pressure:
          fc.p_ref[q] = bc.pressure(x[0], x[1], x[2], time_);
          break;
        case BoundaryKind::slip:
          break;
      }
    }
  };
  ElemBlock<D> ef;
  FacetCondition fc;
  // add the terms of the facets of cell c (slot s) to eb; `uniform`: the cell took
  // cell_kernel_uniform (us holds it, φ is uniform on it), so do its facets, straight into
  // eb; else cd holds cell c
  auto add_facets = [&](Index c, std::size_t s, bool uniform) {
    auto facet_data = [&](const Geometry::Facet& f) {
      FacetData<D> fd;
      for (int j = 0; j < D; ++j) fd.local[j] = f.local[j];
      fd.measure = f.measure;
      return fd;
    };
    if (uniform) {
      for (Index k = g.cell_facet_off[s]; k < g.cell_facet_off[s + 1]; ++k) {
        const auto& grp = g.groups[g.cell_facets[k].first];
        const auto& f = grp.facets[g.cell_facets[k].second];
        facet_condition(grp, f, fc);
        facet_kernel_uniform<D>(cgeo[c], us, facet_data(f), fc, kp, eb, jacobian);
      }
      return;
    }
    E.zero(jacobian);
    for (Index k = g.cell_facet_off[s]; k < g.cell_facet_off[s + 1]; ++k) {
      const auto& grp = g.groups[g.cell_facets[k].first];
      const auto& f = grp.facets[g.cell_facets[k].second];
      facet_condition(grp, f, fc);
      facet_kernel<D>(cd, facet_data(f), fc, kp, E, jacobian);
    }
    interlace<D>(E, ef, jacobian);
    for (int l = 0; l < NB * BS; ++l) eb.r[l] += ef.r[l];
    if (jacobian)
      for (int l = 0; l < NB * BS * NB * BS; ++l) eb.K[l] += ef.K[l];
  };

  for (std::size_t s = 0; s < g.my_cells.size(); ++s) {
    const Index c = g.my_cells[s];
    const Index* cn = mesh_.cell(c);
    prefetch_rows(s + 1);
    const bool uniform = uniform_allowed && gather_uniform(cn);
    if (uniform) {
      cell_kernel_uniform<D>(cgeo[c], us, kp, eb, jacobian);
    } else {
      gather(c);
      cell_kernel<D>(cd, kp, E, jacobian);
      interlace<D>(E, eb, jacobian);
    }
    if (g.cell_facet_off[s + 1] > g.cell_facet_off[s]) add_facets(c, s, uniform);
    scatter(cn, static_cast<Index>(s));
  }
  if (jacobian)  // rows no cell of this rank adds into (other ranks' rows, lone nodes)
    for (Index i = 0; i < static_cast<Index>(row_zeroed.size()); ++i)
      if (!row_zeroed[i]) sys_->zero_block_row(i);
  return sys_->end(jacobian, pinned_);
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
      FacetData<D> fd;
      for (int j = 0; j < D; ++j) fd.local[j] = f.local[j];
      fd.measure = f.measure;
      Vec3 force;
      double vflux = 0.0;
      facet_traction<D>(cd, fd, f.normal, problem_.properties.viscosity, force, vflux);
      bf.force += force;
      bf.velocity_flux += vflux;
      bf.area += f.measure;
      const BoundaryCondition& bc = *grp.bc;
      if (bc.kind == BoundaryKind::pressure) bf.flux += vflux;
      if (bc.kind == BoundaryKind::inflow)
        for (std::size_t q = 0; q < qpts.size(); ++q) {
          const Vec3& x = f.qp[q];
          Vec3 ug;
          if (bc.velocity_function) {
            ug = bc.velocity_function(x, time_);
          } else {
            const double un = bc.normal_velocity_table.empty()
                                  ? bc.normal_velocity(x[0], x[1], x[2], time_)
                                  : bc.normal_velocity_table(time_);
            ug = -un * f.normal;
          }
          bf.flux += qw[q] * f.measure * ug.dot(f.normal);
        }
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
