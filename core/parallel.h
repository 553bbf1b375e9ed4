// MPI start-up and shut-down for the whole process.
//
// The app (and any test that needs MPI) creates one MpiSession first. Libraries that
// need their own start-up after MPI (PETSc in fluid_fem) do it lazily and register their
// shut-down with at_finalize(), which MpiSession runs in reverse order before MPI_Finalize.
// Without an MpiSession (unit tests), rank() is 0 and size() is 1.
#pragma once

#include <functional>

namespace sortflow {

class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

int mpi_rank();
int mpi_size();
bool mpi_initialized();
/// MPI_Barrier on MPI_COMM_WORLD (no-op without MPI).
void mpi_barrier();
/// True on every rank when `flag` is true on any rank (a logical-or reduction; `flag` without MPI).
bool mpi_any(bool flag);
/// Run `f` at shut-down, before MPI_Finalize (last registered first).
void at_finalize(std::function<void()> f);
/// Run and clear the registered shut-down functions (called by ~MpiSession; idempotent).
void run_finalizers();

}  // namespace sortflow
