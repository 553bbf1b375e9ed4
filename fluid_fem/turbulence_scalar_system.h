// A scalar (one unknown per node) sparse linear system A x = b on the mesh's node graph, with
// every PETSc C call kept in turbulence_scalar_system.cpp: the linear algebra of the
// turbulence transport equations (turbulence_k_epsilon.h).
//
// Layout: the same as PetscSystem's (petsc_system.h). The mesh is replicated on every rank;
// rank r owns the contiguous node range [n r / P, n (r+1) / P) and its rows. Callers add
// element contributions into a CSR value array of the whole node graph (values(), entry of
// (i, j) at offset(i, j)) and a right-hand side (rhs(), n entries); each rank adds only the
// cells it assembles, and solve() sends the touched rows to their owners (ADD_VALUES through
// PETSc's stash), so that a row is the sum over all ranks. A Dirichlet row is the caller's:
// it adds nothing into it from cells and, on the owning rank only, 1 on the diagonal and the
// value into rhs. One rank: the value array is copied into PETSc's (the same CSR).
//
// Solver: MATAIJ preallocated exactly from the graph, options prefix `turbulence_` (its own,
// so that -fluid_* choices of the momentum block do not apply here). Defaults: BiCGStab with
// ILU(0) (one rank) or block Jacobi/ILU(0) (several), rtol 1e-10, initial guess = the x
// passed in (Krylov types). Measured on a 14.7k-node axisymmetric jet mesh: BiCGStab/ILU(0)
// ~17 iterations per solve, 2× faster than GMRES(50)/ILU(0) (whose orthogonalisation took 40 %
// of the time) and 3× faster than a sparse LU per solve. The solution is gathered on every rank.
#pragma once

#include <mpi.h>

#include <memory>
#include <string>
#include <vector>

#include "core/types.h"

namespace sortflow::fluid {

struct ScalarSolveResult {
  bool converged = false;
  int iterations = 0;
  int reason = 0;  ///< KSPConvergedReason
};

class ScalarSystem {
 public:
  /// `adj_offsets`, `adj`: the node graph in CSR form, sorted rows, diagonal included.
  ScalarSystem(MPI_Comm comm, Index n_nodes, const std::vector<Index>& adj_offsets,
               const std::vector<Index>& adj);
  ~ScalarSystem();
  ScalarSystem(const ScalarSystem&) = delete;
  ScalarSystem& operator=(const ScalarSystem&) = delete;

  /// Insert "-ksp_type cg ..." with the `turbulence_` prefix added where missing; options also
  /// given on the command line are skipped. Call before the first solve.
  static void insert_options(const std::string& text);

  int rank() const { return rank_; }
  int n_ranks() const { return size_; }
  Index owned_begin() const { return own_begin_; }
  Index owned_end() const { return own_end_; }
  bool owns(Index node) const { return node >= own_begin_ && node < own_end_; }

  /// Position of entry (i, j) in values(); -1 if not in the graph.
  long offset(Index i, Index j) const;
  /// Zero the value array and the right-hand side.
  void begin();
  double* values() { return vals_.data(); }
  double* rhs() { return rhs_.data(); }

  /// Assemble and solve A x = b. x holds the initial guess on entry (all ranks) and the
  /// solution on exit (gathered on every rank).
  ScalarSolveResult solve(std::vector<double>& x);
  /// One Jacobi sweep from x⁺ = max(x, 0) on the last solved system:
  /// x ← x⁺ + diag(A)⁻¹ (b − A x⁺), gathered on every rank. For a Z-matrix with positive
  /// diagonal and b > 0 this gives x_i ≥ b_i / a_ii > 0 at every node, whatever x was.
  void jacobi_sweep_from_positive_part(std::vector<double>& x);
  /// Description of the KSP/PC in use ("gmres/ilu").
  std::string solver_description() const;

 private:
  struct Handles;
  std::unique_ptr<Handles> h_;
  int rank_ = 0, size_ = 1;
  Index n_nodes_ = 0, own_begin_ = 0, own_end_ = 0;
  std::vector<Index> adj_off_, adj_;
  std::vector<double> vals_, rhs_;
};

}  // namespace sortflow::fluid
