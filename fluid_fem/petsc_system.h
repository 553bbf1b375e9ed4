// The PETSc boundary of fluid_fem: a block-sparse matrix, a right-hand side and a KSP, with
// every PETSc C call kept in petsc_system.cpp.
//
// Layout. The mesh is replicated on every rank; rank r owns the contiguous node range
// [n r / P, n (r+1) / P) and the rows of those nodes (global dof = node·bs + component).
// The matrix is MATBAIJ (one column index per bs×bs block: 8.25 B per entry instead of
// AIJ's 12, for the matrix and its ILU factors) or MATAIJ with block size bs (see
// MatrixFormat), preallocated exactly from the node graph (per block row: neighbours in /
// outside the owned range), then filled once with zeros over the whole pattern and locked
// (new nonzeros are an error), so the pattern is reused.
//
// Assembly into precomputed positions. Callers add into a value array laid out as PETSc's
// sequential matrix of that format, with sorted block columns. block_offset(i, j) gives the
// position of block (node i, node j); entry (a, c) of the block lies at
// offset + a·row_step(i) + c·col_step():
//   BAIJ: the blocks of the pattern one after the other, each bs×bs column-major
//         (row_step 1, col_step bs), as MATSEQBAIJ stores them;
//   AIJ:  block row i is bs consecutive rows of n_i·bs columns (row_step = n_i·bs, col_step 1).
// On one rank that array *is* PETSc's value array (MatSeqBAIJGetArray / MatSeqAIJGetArray),
// so nothing is copied; on several ranks it is a local buffer sent with one
// MatSetValuesBlocked per touched block row (a BAIJ block row is copied to row-oriented order
// first; off-rank rows travel in PETSc's stash).
//
// Solver: options prefix `fluid_`. Defaults (overridable from the options database):
// MUMPS LU for up to `direct_limit` dofs, else GMRES(100) + ILU(0) (one rank) or ASM/ILU(0)
// (several), rtol 1e-8. Krylov preconditioners are reused across solves until the iteration
// count grows (a reused factorisation: the jig's matrices change little from step to step).
// Inserting options: `insert_options` adds the prefix and skips names given on the command line, so
// the command line wins over the case file.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "core/types.h"

namespace sortflow::fluid {

/// Initialise PETSc once (no-op if already done), on the MPI that core/parallel.h started.
/// Pass the program's arguments so that -fluid_* options of the command line apply; without
/// them only PETSC_OPTIONS and the case file's petsc_options are seen. PetscFinalize is
/// registered with sortflow::at_finalize (if PETSc was started here).
void ensure_petsc_initialized(int* argc = nullptr, char*** argv = nullptr);

/// Storage of the matrix. `automatic`: `-fluid_mat_type aij|baij` if given, else BAIJ when
/// the preconditioner (`-fluid_pc_type`, default ILU/ASM) is one of ilu, asm, bjacobi,
/// jacobi, pbjacobi, sor, none (their BAIJ kernels work block by block: block ILU(0) is ILU(0)
/// on the block pattern, the same factors up to round-off), and AIJ for everything else
/// (MUMPS LU, the default up to `direct_limit` dofs, and fieldsplit, gamg, hypre, ...).
enum class MatrixFormat { automatic, aij, baij };

struct LinearSolveResult {
  bool converged = false;
  int iterations = 0;
  int reason = 0;  ///< KSPConvergedReason
  double seconds = 0.0;
};

/// Insert "-ksp_type gmres -pc_type asm ..." into PETSc's options database with `prefix`
/// (e.g. "fluid_") added where missing; options also given on the command line are skipped
/// (they take precedence). std::invalid_argument for a token that is not an option name.
void insert_petsc_options(const std::string& text, const std::string& prefix);

class PetscSystem {
 public:
  /// `adj_offsets`, `adj`: the node graph in CSR form, sorted rows, diagonal included.
  PetscSystem(MPI_Comm comm, Index n_nodes, int block_size, const std::vector<Index>& adj_offsets,
              const std::vector<Index>& adj, long direct_limit = 150000,
              MatrixFormat format = MatrixFormat::automatic);
  ~PetscSystem();
  PetscSystem(const PetscSystem&) = delete;
  PetscSystem& operator=(const PetscSystem&) = delete;

  /// insert_petsc_options(text, "fluid_"). Call before the first solve.
  static void insert_options(const std::string& text);

  int rank() const { return rank_; }
  int n_ranks() const { return size_; }
  Index owner(Index node) const;
  Index owned_begin() const { return own_begin_; }
  Index owned_end() const { return own_end_; }
  int block_size() const { return bs_; }
  long n_dofs() const { return static_cast<long>(n_nodes_) * bs_; }
  long n_nonzeros() const { return static_cast<long>(adj_.size()) * bs_ * bs_; }

  /// BAIJ or AIJ (never `automatic`).
  MatrixFormat format() const { return format_; }
  /// True for BAIJ: each block is bs×bs contiguous, column-major.
  bool blocked() const { return format_ == MatrixFormat::baij; }
  /// Position of block (row_node, col_node) in the value array; -1 if not in the pattern.
  long block_offset(Index row_node, Index col_node) const;
  /// Entry (a, c) of a block of block row `row_node` is at offset + a·row_step + c·col_step.
  long row_step(Index row_node) const {
    return blocked() ? 1 : static_cast<long>(adj_off_[row_node + 1] - adj_off_[row_node]) * bs_;
  }
  long col_step() const { return blocked() ? bs_ : 1; }
  /// Rows (nodes) this rank adds to; only they are sent in the MPI path. Default: all.
  void set_touched_rows(const std::vector<char>& touched);

  /// Start an assembly: zeroed residual array (n_nodes·bs) and, if `matrix`, the value array,
  /// zeroed unless `zero_values` is false: then the caller zeroes every block row with
  /// zero_block_row before adding into it (while it is in cache anyway).
  void begin(bool matrix, bool zero_values = true);
  /// Zero the values of block row `row_node` (bs rows, all their columns).
  void zero_block_row(Index row_node) {
    const long b = static_cast<long>(adj_off_[row_node]) * bs_ * bs_;
    const long e = static_cast<long>(adj_off_[row_node + 1]) * bs_ * bs_;
    std::fill(vals_ + b, vals_ + e, 0.0);
  }
  double* values() { return vals_; }
  double* residual() { return res_.data(); }
  /// Finish: transfer, assemble, then pin the given global dofs (identity row, residual 0).
  /// Returns the global residual 2-norm.
  double end(bool matrix, const std::vector<long>& pinned);

  /// Solve J dx = r with the last assembled J and r; dx (n_nodes·bs) is gathered on every rank.
  LinearSolveResult solve(std::vector<double>& dx);
  /// The last assembled residual, gathered on every rank (n_nodes·bs).
  std::vector<double> gathered_residual();
  /// J v for a full (replicated) vector v, gathered on every rank.
  std::vector<double> multiply(const std::vector<double>& v);
  /// Keep Krylov preconditioners across solves while they work (default on; see solve()).
  void set_reuse_preconditioner(bool on) { reuse_pc_ = on; }
  /// The next solve builds the preconditioner anew (a checkpoint: a restarted run has none).
  void forget_preconditioner() { have_pc_ = false; }
  long n_preconditioner_builds() const { return n_pc_rebuilds_; }
  /// Description of the KSP/PC in use ("preonly/lu(mumps)", "gmres/asm", ...).
  std::string solver_description() const;

 private:
  struct Handles;
  void create_matrix();
  bool petsc_has_our_block_csr();
  bool petsc_has_our_csr();
  void create_solver(bool direct);
  std::unique_ptr<Handles> h_;
  int rank_ = 0, size_ = 1, bs_ = 1;
  MatrixFormat format_ = MatrixFormat::aij;
  Index n_nodes_ = 0, own_begin_ = 0, own_end_ = 0;
  std::vector<Index> adj_off_, adj_;
  std::vector<char> touched_;
  std::vector<double> local_vals_, res_;
  double* vals_ = nullptr;
  bool direct_write_ = false;
  long nnz_ = 0;
  bool reuse_pc_ = true, have_pc_ = false;
  int its_after_rebuild_ = 0;
  long n_pc_rebuilds_ = 0;
};

}  // namespace sortflow::fluid
