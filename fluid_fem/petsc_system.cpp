#include "fluid_fem/petsc_system.h"

#include <petscksp.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "core/parallel.h"

namespace sortflow::fluid {

namespace {

void check(PetscErrorCode ierr, const char* what) {
  if (ierr) throw std::runtime_error(std::string("PETSc error in ") + what);
}

/// The string value of option -fluid_<name>, or "" if not set.
std::string fluid_option(const char* name) {
  char buf[256] = {};
  PetscBool set = PETSC_FALSE;
  check(PetscOptionsGetString(nullptr, "fluid_", name, buf, sizeof buf, &set),
        "PetscOptionsGetString");
  return set ? std::string(buf) : std::string();
}

/// See MatrixFormat: the explicit request, else -fluid_mat_type, else by preconditioner.
MatrixFormat resolve_format(MatrixFormat requested, bool direct_default) {
  if (requested != MatrixFormat::automatic) return requested;
  const std::string mt = fluid_option("-mat_type");
  if (mt == "aij") return MatrixFormat::aij;
  if (mt == "baij") return MatrixFormat::baij;
  if (!mt.empty())
    throw std::invalid_argument("PETSc option -fluid_mat_type must be aij or baij, got '" + mt +
                                "'");
  std::string pc = fluid_option("-pc_type");
  if (pc.empty()) pc = direct_default ? PCLU : PCILU;
  for (const char* blockwise : {PCILU, PCASM, PCBJACOBI, PCJACOBI, PCPBJACOBI, PCSOR, PCNONE})
    if (pc == blockwise) return MatrixFormat::baij;
  return MatrixFormat::aij;
}

}  // namespace

void ensure_petsc_initialized(int* argc, char*** argv) {
  PetscBool done = PETSC_FALSE;
  PetscInitialized(&done);
  if (done) return;
  check(PetscInitialize(argc, argv, nullptr, nullptr), "PetscInitialize");
  at_finalize([] { PetscFinalize(); });
}

struct PetscSystem::Handles {
  MPI_Comm comm = MPI_COMM_NULL;
  Mat A = nullptr;
  Vec r = nullptr, dx = nullptr, dx_all = nullptr;
  VecScatter to_all = nullptr;
  KSP ksp = nullptr;
  std::vector<PetscInt> cols;  ///< block columns of all rows (PetscInt copy of adj)

  /// The distributed vector v gathered on every rank (through dx_all): its n entries.
  void gather(Vec v, std::vector<double>& out, std::size_t n) {
    check(VecScatterBegin(to_all, v, dx_all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
    check(VecScatterEnd(to_all, v, dx_all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
    const PetscScalar* a = nullptr;
    check(VecGetArrayRead(dx_all, &a), "VecGetArrayRead");
    out.assign(a, a + n);
    check(VecRestoreArrayRead(dx_all, &a), "VecRestoreArrayRead");
  }
};

void insert_petsc_options(const std::string& text, const std::string& prefix) {
  const auto is_option_name = [](const std::string& t) {
    return t.size() > 1 && t[0] == '-' && !std::isdigit(static_cast<unsigned char>(t[1])) && t[1] != '.';
  };
  std::istringstream in(text);
  std::vector<std::string> tokens;
  for (std::string t; in >> t;) tokens.push_back(t);
  int argc = 0;
  char** argv = nullptr;
  PetscGetArgs(&argc, &argv);
  auto on_command_line = [&](const std::string& name) {
    for (int i = 1; i < argc; ++i)
      if (name == argv[i]) return true;
    return false;
  };
  const std::string dash_prefix = "-" + prefix;
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    std::string name = tokens[i];
    if (!is_option_name(name)) throw std::invalid_argument("PETSc option expected, got '" + name + "'");
    if (name.rfind(dash_prefix, 0) != 0) name = dash_prefix + name.substr(1);
    std::string value;
    if (i + 1 < tokens.size() && !is_option_name(tokens[i + 1])) value = tokens[++i];
    if (on_command_line(name)) continue;
    check(PetscOptionsSetValue(nullptr, name.c_str(), value.empty() ? nullptr : value.c_str()),
          "PetscOptionsSetValue");
  }
}

void PetscSystem::insert_options(const std::string& text) { insert_petsc_options(text, "fluid_"); }

PetscSystem::PetscSystem(MPI_Comm comm, Index n_nodes, int block_size,
                         const std::vector<Index>& adj_offsets, const std::vector<Index>& adj,
                         long direct_limit, MatrixFormat format)
    : h_(std::make_unique<Handles>()),
      bs_(block_size),
      n_nodes_(n_nodes),
      adj_off_(adj_offsets),
      adj_(adj) {
  h_->comm = comm;
  MPI_Comm_rank(comm, &rank_);
  MPI_Comm_size(comm, &size_);
  own_begin_ = static_cast<Index>(static_cast<long>(n_nodes) * rank_ / size_);
  own_end_ = static_cast<Index>(static_cast<long>(n_nodes) * (rank_ + 1) / size_);
  nnz_ = static_cast<long>(adj_.size()) * bs_ * bs_;
  touched_.assign(n_nodes_, 1);
  res_.assign(static_cast<std::size_t>(n_nodes_) * bs_, 0.0);
  h_->cols.assign(adj_.begin(), adj_.end());

  const bool direct_default = n_dofs() <= direct_limit;
  format_ = resolve_format(format, direct_default);
  create_matrix();
  // Sequential: write into PETSc's value array directly if its (block) CSR equals ours.
  if (size_ == 1) direct_write_ = blocked() ? petsc_has_our_block_csr() : petsc_has_our_csr();
  if (!direct_write_) {
    local_vals_.assign(static_cast<std::size_t>(nnz_), 0.0);
    vals_ = local_vals_.data();
  }
  check(MatCreateVecs(h_->A, &h_->dx, &h_->r), "MatCreateVecs");
  check(VecSetBlockSize(h_->r, bs_), "VecSetBlockSize");
  check(VecScatterCreateToAll(h_->dx, &h_->to_all, &h_->dx_all), "VecScatterCreateToAll");
  create_solver(direct_default);
}

/// The matrix, preallocated exactly from the node graph (per owned block row: columns in /
/// outside the owned range), its whole pattern filled with explicit zeros, then locked.
void PetscSystem::create_matrix() {
  const PetscInt n_local = static_cast<PetscInt>(own_end_ - own_begin_) * bs_;
  const PetscInt n_global = static_cast<PetscInt>(n_nodes_) * bs_;
  std::vector<PetscInt> dnnz(own_end_ - own_begin_), onnz(own_end_ - own_begin_);
  for (Index i = own_begin_; i < own_end_; ++i) {
    PetscInt d = 0, o = 0;
    for (Index k = adj_off_[i]; k < adj_off_[i + 1]; ++k)
      (adj_[k] >= own_begin_ && adj_[k] < own_end_) ? ++d : ++o;
    dnnz[i - own_begin_] = d;
    onnz[i - own_begin_] = o;
  }
  Mat& A = h_->A;
  check(MatCreate(h_->comm, &A), "MatCreate");
  check(MatSetSizes(A, n_local, n_local, n_global, n_global), "MatSetSizes");
  check(MatSetType(A, blocked() ? MATBAIJ : MATAIJ), "MatSetType");
  check(MatSetBlockSize(A, bs_), "MatSetBlockSize");
  check(MatXAIJSetPreallocation(A, bs_, dnnz.data(), onnz.data(), nullptr, nullptr),
        "MatXAIJSetPreallocation");
  std::vector<double> zeros;
  for (Index i = own_begin_; i < own_end_; ++i) {
    const PetscInt row = i, nc = adj_off_[i + 1] - adj_off_[i];
    zeros.assign(static_cast<std::size_t>(nc) * bs_ * bs_, 0.0);
    check(MatSetValuesBlocked(A, 1, &row, nc, h_->cols.data() + adj_off_[i], zeros.data(),
                              INSERT_VALUES),
          "MatSetValuesBlocked");
  }
  check(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  check(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  check(MatSetOption(A, MAT_NEW_NONZERO_LOCATION_ERR, PETSC_TRUE), "MatSetOption");
  check(MatSetOption(A, MAT_KEEP_NONZERO_PATTERN, PETSC_TRUE), "MatSetOption");
}

/// One rank, BAIJ: PETSc's block CSR is our node graph.
bool PetscSystem::petsc_has_our_block_csr() {
  PetscInt nrows = 0;
  const PetscInt *ia = nullptr, *ja = nullptr;
  PetscBool done = PETSC_FALSE;
  check(MatGetRowIJ(h_->A, 0, PETSC_FALSE, PETSC_TRUE, &nrows, &ia, &ja, &done), "MatGetRowIJ");
  bool same = done && nrows == n_nodes_ && ia[nrows] == static_cast<PetscInt>(adj_.size());
  for (Index i = 0; same && i <= n_nodes_; ++i) same = ia[i] == adj_off_[i];
  for (std::size_t k = 0; same && k < adj_.size(); ++k) same = ja[k] == adj_[k];
  check(MatRestoreRowIJ(h_->A, 0, PETSC_FALSE, PETSC_TRUE, &nrows, &ia, &ja, &done),
        "MatRestoreRowIJ");
  return same;
}

/// One rank, AIJ: PETSc's CSR has the rows and columns block_offset and row_step describe.
bool PetscSystem::petsc_has_our_csr() {
  PetscInt nrows = 0;
  const PetscInt *ia = nullptr, *ja = nullptr;
  PetscBool done = PETSC_FALSE;
  check(MatGetRowIJ(h_->A, 0, PETSC_FALSE, PETSC_FALSE, &nrows, &ia, &ja, &done), "MatGetRowIJ");
  bool same = done && nrows == n_dofs() && ia[nrows] == nnz_;
  for (Index i = 0; same && i < n_nodes_; ++i)
    for (int a = 0; same && a < bs_; ++a) {
      const PetscInt row = i * bs_ + a;
      PetscInt pos = ia[row];
      if (pos != block_offset(i, adj_[adj_off_[i]]) + a * row_step(i)) same = false;
      for (Index k = adj_off_[i]; same && k < adj_off_[i + 1]; ++k)
        for (int c = 0; c < bs_; ++c, ++pos)
          if (ja[pos] != adj_[k] * bs_ + c) same = false;
    }
  check(MatRestoreRowIJ(h_->A, 0, PETSC_FALSE, PETSC_FALSE, &nrows, &ia, &ja, &done),
        "MatRestoreRowIJ");
  return same;
}

/// The KSP (prefix fluid_): MUMPS LU up to direct_limit dofs, else GMRES(100) with ILU(0)
/// (one rank) or ASM (several), rtol 1e-8; then the options database.
void PetscSystem::create_solver(bool direct) {
  KSP& ksp = h_->ksp;
  check(KSPCreate(h_->comm, &ksp), "KSPCreate");
  check(KSPSetOptionsPrefix(ksp, "fluid_"), "KSPSetOptionsPrefix");
  PC pc;
  check(KSPGetPC(ksp, &pc), "KSPGetPC");
  if (direct) {
    check(KSPSetType(ksp, KSPPREONLY), "KSPSetType");
    check(PCSetType(pc, PCLU), "PCSetType");
    check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
  } else {
    check(KSPSetType(ksp, KSPGMRES), "KSPSetType");
    check(KSPGMRESSetRestart(ksp, 100), "KSPGMRESSetRestart");
    check(PCSetType(pc, size_ == 1 ? PCILU : PCASM), "PCSetType");
    check(KSPSetTolerances(ksp, 1e-8, 1e-30, PETSC_DEFAULT, 1000), "KSPSetTolerances");
  }
  check(KSPSetOperators(ksp, h_->A, h_->A), "KSPSetOperators");
  check(KSPSetFromOptions(ksp), "KSPSetFromOptions");
}

PetscSystem::~PetscSystem() {
  if (h_->ksp) KSPDestroy(&h_->ksp);
  if (h_->to_all) VecScatterDestroy(&h_->to_all);
  if (h_->dx_all) VecDestroy(&h_->dx_all);
  if (h_->dx) VecDestroy(&h_->dx);
  if (h_->r) VecDestroy(&h_->r);
  if (h_->A) MatDestroy(&h_->A);
}

Index PetscSystem::owner(Index node) const {
  // inverse of own_begin = n r / P (floor): search the few candidate ranks
  int r = static_cast<int>(static_cast<long>(node) * size_ / std::max<Index>(n_nodes_, 1));
  r = std::min(std::max(r, 0), size_ - 1);
  auto begin = [&](int q) { return static_cast<Index>(static_cast<long>(n_nodes_) * q / size_); };
  while (r > 0 && node < begin(r)) --r;
  while (r + 1 < size_ && node >= begin(r + 1)) ++r;
  return r;
}

long PetscSystem::block_offset(Index row_node, Index col_node) const {
  const Index* b = adj_.data() + adj_off_[row_node];
  const Index* e = adj_.data() + adj_off_[row_node + 1];
  const Index* it = std::lower_bound(b, e, col_node);
  if (it == e || *it != col_node) return -1;
  const long k = it - b;  // position in the block row
  if (blocked()) return (static_cast<long>(adj_off_[row_node]) + k) * bs_ * bs_;
  return static_cast<long>(adj_off_[row_node]) * bs_ * bs_ + k * bs_;
}

void PetscSystem::set_touched_rows(const std::vector<char>& touched) {
  touched_ = touched;
}

void PetscSystem::begin(bool matrix, bool zero_values) {
  std::fill(res_.begin(), res_.end(), 0.0);
  if (!matrix) return;
  if (direct_write_) {
    PetscScalar* a = nullptr;
    if (blocked())
      check(MatSeqBAIJGetArray(h_->A, &a), "MatSeqBAIJGetArray");
    else
      check(MatSeqAIJGetArray(h_->A, &a), "MatSeqAIJGetArray");
    vals_ = a;
  }
  if (zero_values) std::memset(vals_, 0, sizeof(double) * static_cast<std::size_t>(nnz_));
}

double PetscSystem::end(bool matrix, const std::vector<long>& pinned) {
  Mat A = h_->A;
  Vec r = h_->r;
  if (matrix) {
    if (direct_write_) {
      if (blocked()) {
        // (unlike the AIJ one, the BAIJ restore leaves the object state as it is; the
        // MatAssemblyEnd below advances it, so the KSP sees a new matrix)
        check(MatSeqBAIJRestoreArray(A, &vals_), "MatSeqBAIJRestoreArray");
      } else {
        check(MatSeqAIJRestoreArray(A, &vals_), "MatSeqAIJRestoreArray");
      }
      vals_ = nullptr;
    } else {
      check(MatZeroEntries(A), "MatZeroEntries");
      std::vector<double> row_major;  // BAIJ: a block row of column-major blocks, as bs rows
      for (Index i = 0; i < n_nodes_; ++i) {
        if (!touched_[i]) continue;
        const PetscInt row = i, nc = adj_off_[i + 1] - adj_off_[i];
        const double* v = vals_ + static_cast<long>(adj_off_[i]) * bs_ * bs_;
        if (blocked()) {
          row_major.resize(static_cast<std::size_t>(nc) * bs_ * bs_);
          for (PetscInt k = 0; k < nc; ++k)
            for (int a = 0; a < bs_; ++a)
              for (int c = 0; c < bs_; ++c)
                row_major[(static_cast<std::size_t>(a) * nc + k) * bs_ + c] =
                    v[(k * bs_ + c) * bs_ + a];
          v = row_major.data();
        }
        check(MatSetValuesBlocked(A, 1, &row, nc, h_->cols.data() + adj_off_[i], v, ADD_VALUES),
              "MatSetValuesBlocked");
      }
    }
    check(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
    check(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  }
  if (size_ == 1) {
    PetscScalar* a = nullptr;
    check(VecGetArray(r, &a), "VecGetArray");
    std::copy(res_.begin(), res_.end(), a);
    check(VecRestoreArray(r, &a), "VecRestoreArray");
  } else {
    check(VecSet(r, 0.0), "VecSet");
    for (Index i = 0; i < n_nodes_; ++i) {
      if (!touched_[i]) continue;
      const PetscInt row = i;
      check(VecSetValuesBlocked(r, 1, &row, res_.data() + static_cast<long>(i) * bs_, ADD_VALUES),
            "VecSetValuesBlocked");
    }
    check(VecAssemblyBegin(r), "VecAssemblyBegin");
    check(VecAssemblyEnd(r), "VecAssemblyEnd");
  }
  // Pinned dofs: identity row, zero residual (only the owner lists them).
  std::vector<PetscInt> rows;
  for (long g : pinned)
    if (owner(static_cast<Index>(g / bs_)) == rank_) rows.push_back(static_cast<PetscInt>(g));
  if (matrix)
    check(MatZeroRows(A, static_cast<PetscInt>(rows.size()), rows.data(), 1.0, nullptr, nullptr),
          "MatZeroRows");
  for (PetscInt g : rows) check(VecSetValue(r, g, 0.0, INSERT_VALUES), "VecSetValue");
  check(VecAssemblyBegin(r), "VecAssemblyBegin");
  check(VecAssemblyEnd(r), "VecAssemblyEnd");
  PetscReal norm = 0.0;
  check(VecNorm(r, NORM_2, &norm), "VecNorm");
  return norm;
}

LinearSolveResult PetscSystem::solve(std::vector<double>& dx) {
  const auto t0 = std::chrono::steady_clock::now();
  LinearSolveResult out;
  // Krylov solvers keep the preconditioner (ILU/ASM factors) of an earlier matrix while the
  // iteration count stays below 1.5× (+5) the count right after the last rebuild; a failure
  // or a growth triggers a rebuild. Direct solves (preonly) always refactor.
  KSPType kt;
  check(KSPGetType(h_->ksp, &kt), "KSPGetType");
  const bool krylov = kt && std::strcmp(kt, KSPPREONLY) != 0;
  const bool reuse = krylov && reuse_pc_ && have_pc_;
  check(KSPSetReusePreconditioner(h_->ksp, reuse ? PETSC_TRUE : PETSC_FALSE),
        "KSPSetReusePreconditioner");
  check(KSPSetOperators(h_->ksp, h_->A, h_->A), "KSPSetOperators");
  check(KSPSolve(h_->ksp, h_->r, h_->dx), "KSPSolve");
  KSPConvergedReason reason;
  PetscInt its = 0;
  check(KSPGetConvergedReason(h_->ksp, &reason), "KSPGetConvergedReason");
  check(KSPGetIterationNumber(h_->ksp, &its), "KSPGetIterationNumber");
  if (reuse && (reason <= 0 || its > 1.5 * its_after_rebuild_ + 5)) {
    // stale preconditioner: rebuild and solve again
    ++n_pc_rebuilds_;
    check(KSPSetReusePreconditioner(h_->ksp, PETSC_FALSE), "KSPSetReusePreconditioner");
    check(KSPSetOperators(h_->ksp, h_->A, h_->A), "KSPSetOperators");
    PetscInt its1 = its;
    check(KSPSolve(h_->ksp, h_->r, h_->dx), "KSPSolve");
    check(KSPGetConvergedReason(h_->ksp, &reason), "KSPGetConvergedReason");
    check(KSPGetIterationNumber(h_->ksp, &its), "KSPGetIterationNumber");
    its_after_rebuild_ = static_cast<int>(its);
    its += its1;
  } else if (!reuse) {
    its_after_rebuild_ = static_cast<int>(its);
    if (krylov) ++n_pc_rebuilds_;
  }
  have_pc_ = reason > 0;
  out.reason = static_cast<int>(reason);
  out.iterations = static_cast<int>(its);
  out.converged = reason > 0;
  h_->gather(h_->dx, dx, static_cast<std::size_t>(n_dofs()));
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::vector<double> PetscSystem::gathered_residual() {
  std::vector<double> out;
  h_->gather(h_->r, out, static_cast<std::size_t>(n_dofs()));
  return out;
}

std::vector<double> PetscSystem::multiply(const std::vector<double>& v) {
  PetscScalar* a = nullptr;
  check(VecGetArray(h_->dx, &a), "VecGetArray");
  std::copy(v.begin() + static_cast<long>(own_begin_) * bs_,
            v.begin() + static_cast<long>(own_end_) * bs_, a);
  check(VecRestoreArray(h_->dx, &a), "VecRestoreArray");
  Vec y;
  check(VecDuplicate(h_->dx, &y), "VecDuplicate");
  check(MatMult(h_->A, h_->dx, y), "MatMult");
  std::vector<double> out;
  h_->gather(y, out, static_cast<std::size_t>(n_dofs()));
  VecDestroy(&y);
  return out;
}

std::string PetscSystem::solver_description() const {
  KSPType kt;
  PCType pt;
  PC pc;
  KSPGetType(h_->ksp, &kt);
  KSPGetPC(h_->ksp, &pc);
  PCGetType(pc, &pt);
  std::string s = std::string(kt ? kt : "?") + "/" + (pt ? pt : "?");
  MatSolverType st = nullptr;
  if (pt && (std::string(pt) == PCLU || std::string(pt) == PCCHOLESKY)) {
    PCFactorGetMatSolverType(pc, &st);
    if (st) {
      s += '(';
      s.append(st);
      s += ')';
    }
  }
  return s + (blocked() ? ", baij" : ", aij");
}

}  // namespace sortflow::fluid
