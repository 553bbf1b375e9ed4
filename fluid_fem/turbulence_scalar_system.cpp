#include "fluid_fem/turbulence_scalar_system.h"

#include <petscksp.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "fluid_fem/petsc_system.h"

namespace sortflow::fluid {

namespace {

void check(PetscErrorCode ierr, const char* what) {
  if (ierr) throw std::runtime_error(std::string("PETSc error in ") + what);
}

}  // namespace

struct ScalarSystem::Handles {
  MPI_Comm comm = MPI_COMM_NULL;
  Mat A = nullptr;
  Vec b = nullptr, x = nullptr, x_all = nullptr;
  VecScatter to_all = nullptr;
  KSP ksp = nullptr;
  std::vector<PetscInt> cols;

  void gather(Vec v, std::vector<double>& out, std::size_t n) {
    check(VecScatterBegin(to_all, v, x_all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
    check(VecScatterEnd(to_all, v, x_all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
    const PetscScalar* a = nullptr;
    check(VecGetArrayRead(x_all, &a), "VecGetArrayRead");
    out.assign(a, a + n);
    check(VecRestoreArrayRead(x_all, &a), "VecRestoreArrayRead");
  }
  /// The owned part [b, e) of a replicated vector into v.
  void scatter_owned(const std::vector<double>& full, Index b, Index e, Vec v) {
    PetscScalar* a = nullptr;
    check(VecGetArray(v, &a), "VecGetArray");
    std::copy(full.begin() + b, full.begin() + e, a);
    check(VecRestoreArray(v, &a), "VecRestoreArray");
  }
};

void ScalarSystem::insert_options(const std::string& text) { insert_petsc_options(text, "turbulence_"); }

ScalarSystem::ScalarSystem(MPI_Comm comm, Index n_nodes, const std::vector<Index>& adj_offsets,
                           const std::vector<Index>& adj)
    : h_(std::make_unique<Handles>()), n_nodes_(n_nodes), adj_off_(adj_offsets), adj_(adj) {
  h_->comm = comm;
  MPI_Comm_rank(comm, &rank_);
  MPI_Comm_size(comm, &size_);
  own_begin_ = static_cast<Index>(static_cast<long>(n_nodes) * rank_ / size_);
  own_end_ = static_cast<Index>(static_cast<long>(n_nodes) * (rank_ + 1) / size_);
  vals_.assign(adj_.size(), 0.0);
  rhs_.assign(n_nodes_, 0.0);
  h_->cols.assign(adj_.begin(), adj_.end());

  Mat& A = h_->A;
  const PetscInt n_local = own_end_ - own_begin_;
  check(MatCreate(comm, &A), "MatCreate");
  check(MatSetSizes(A, n_local, n_local, n_nodes_, n_nodes_), "MatSetSizes");
  check(MatSetType(A, MATAIJ), "MatSetType");
  if (size_ == 1) {
    // exactly our CSR: solve() then copies the value array in one go
    std::vector<PetscInt> ia(adj_off_.begin(), adj_off_.end());
    check(MatSeqAIJSetPreallocationCSR(A, ia.data(), h_->cols.data(), nullptr),
          "MatSeqAIJSetPreallocationCSR");
  } else {
    std::vector<PetscInt> dnnz(n_local), onnz(n_local);
    for (Index i = own_begin_; i < own_end_; ++i)
      for (Index k = adj_off_[i]; k < adj_off_[i + 1]; ++k)
        ++(owns(adj_[k]) ? dnnz : onnz)[i - own_begin_];
    check(MatMPIAIJSetPreallocation(A, 0, dnnz.data(), 0, onnz.data()),
          "MatMPIAIJSetPreallocation");
  }
  check(MatSetOption(A, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE), "MatSetOption");
  check(MatCreateVecs(A, &h_->x, &h_->b), "MatCreateVecs");
  check(VecScatterCreateToAll(h_->x, &h_->to_all, &h_->x_all), "VecScatterCreateToAll");

  KSP& ksp = h_->ksp;
  check(KSPCreate(comm, &ksp), "KSPCreate");
  check(KSPSetOptionsPrefix(ksp, "turbulence_"), "KSPSetOptionsPrefix");
  PC pc;
  check(KSPGetPC(ksp, &pc), "KSPGetPC");
  check(KSPSetType(ksp, KSPBCGS), "KSPSetType");
  check(PCSetType(pc, size_ == 1 ? PCILU : PCBJACOBI), "PCSetType");
  check(KSPSetTolerances(ksp, 1e-10, 1e-300, 1e300, 2000),
        "KSPSetTolerances");  // no dtol: a new system may start far from the old x
  check(KSPSetFromOptions(ksp), "KSPSetFromOptions");
}

ScalarSystem::~ScalarSystem() {
  if (h_->ksp) KSPDestroy(&h_->ksp);
  if (h_->to_all) VecScatterDestroy(&h_->to_all);
  if (h_->x_all) VecDestroy(&h_->x_all);
  if (h_->x) VecDestroy(&h_->x);
  if (h_->b) VecDestroy(&h_->b);
  if (h_->A) MatDestroy(&h_->A);
}

long ScalarSystem::offset(Index i, Index j) const {
  const Index* b = adj_.data() + adj_off_[i];
  const Index* e = adj_.data() + adj_off_[i + 1];
  const Index* it = std::lower_bound(b, e, j);
  if (it == e || *it != j) return -1;
  return it - adj_.data();
}

void ScalarSystem::begin() {
  std::fill(vals_.begin(), vals_.end(), 0.0);
  std::fill(rhs_.begin(), rhs_.end(), 0.0);
}

ScalarSolveResult ScalarSystem::solve(std::vector<double>& x) {
  Mat A = h_->A;
  Vec b = h_->b;
  if (size_ == 1) {
    PetscScalar* a = nullptr;
    check(MatSeqAIJGetArray(A, &a), "MatSeqAIJGetArray");
    std::copy(vals_.begin(), vals_.end(), a);
    check(MatSeqAIJRestoreArray(A, &a), "MatSeqAIJRestoreArray");
    h_->scatter_owned(rhs_, 0, n_nodes_, b);
  } else {
    check(MatZeroEntries(A), "MatZeroEntries");
    check(VecSet(b, 0.0), "VecSet");
    for (Index i = 0; i < n_nodes_; ++i) {
      const Index k0 = adj_off_[i], k1 = adj_off_[i + 1];
      bool touched = rhs_[i] != 0.0;
      for (Index k = k0; k < k1 && !touched; ++k) touched = vals_[k] != 0.0;
      if (!touched) continue;
      const PetscInt row = i;
      check(MatSetValues(A, 1, &row, k1 - k0, h_->cols.data() + k0, vals_.data() + k0, ADD_VALUES),
            "MatSetValues");
      check(VecSetValue(b, row, rhs_[i], ADD_VALUES), "VecSetValue");
    }
    check(VecAssemblyBegin(b), "VecAssemblyBegin");
    check(VecAssemblyEnd(b), "VecAssemblyEnd");
  }
  check(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  check(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  h_->scatter_owned(x, own_begin_, own_end_, h_->x);
  check(KSPSetOperators(h_->ksp, A, A), "KSPSetOperators");
  KSPType kt;
  check(KSPGetType(h_->ksp, &kt), "KSPGetType");
  const bool krylov = kt && std::strcmp(kt, KSPPREONLY) != 0;
  check(KSPSetInitialGuessNonzero(h_->ksp, krylov ? PETSC_TRUE : PETSC_FALSE),
        "KSPSetInitialGuessNonzero");
  check(KSPSolve(h_->ksp, b, h_->x), "KSPSolve");
  KSPConvergedReason reason;
  PetscInt its = 0;
  check(KSPGetConvergedReason(h_->ksp, &reason), "KSPGetConvergedReason");
  check(KSPGetIterationNumber(h_->ksp, &its), "KSPGetIterationNumber");
  h_->gather(h_->x, x, static_cast<std::size_t>(n_nodes_));
  ScalarSolveResult out;
  out.converged = reason > 0;
  out.iterations = static_cast<int>(its);
  out.reason = static_cast<int>(reason);
  return out;
}

void ScalarSystem::jacobi_sweep_from_positive_part(std::vector<double>& x) {
  std::vector<double> xp(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) xp[i] = std::max(x[i], 0.0);
  Vec v = h_->x, r, d;
  h_->scatter_owned(xp, own_begin_, own_end_, v);
  check(VecDuplicate(v, &r), "VecDuplicate");
  check(VecDuplicate(v, &d), "VecDuplicate");
  check(MatMult(h_->A, v, r), "MatMult");             // r = A x⁺
  check(VecAYPX(r, -1.0, h_->b), "VecAYPX");          // r = b − A x⁺
  check(MatGetDiagonal(h_->A, d), "MatGetDiagonal");  // d = diag(A)
  check(VecPointwiseDivide(r, r, d), "VecPointwiseDivide");
  check(VecAXPY(v, 1.0, r), "VecAXPY");  // x⁺ + D⁻¹ (b − A x⁺)
  h_->gather(v, x, static_cast<std::size_t>(n_nodes_));
  VecDestroy(&r);
  VecDestroy(&d);
}

std::string ScalarSystem::solver_description() const {
  KSPType kt;
  PCType pt;
  PC pc;
  KSPGetType(h_->ksp, &kt);
  KSPGetPC(h_->ksp, &pc);
  PCGetType(pc, &pt);
  return std::string(kt ? kt : "?") + "/" + (pt ? pt : "?");
}

}  // namespace sortflow::fluid
