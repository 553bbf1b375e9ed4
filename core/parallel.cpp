#include "core/parallel.h"

#include <mpi.h>

#include <vector>

namespace sortflow {

namespace {
std::vector<std::function<void()>>& finalizers() {
  static std::vector<std::function<void()>> f;
  return f;
}
bool owns_mpi = false;
}  // namespace

MpiSession::MpiSession(int* argc, char*** argv) {
  int init = 0;
  MPI_Initialized(&init);
  if (!init) {
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    owns_mpi = true;
  }
}

MpiSession::~MpiSession() {
  run_finalizers();
  int fin = 0;
  MPI_Finalized(&fin);
  if (owns_mpi && !fin) MPI_Finalize();
}

bool mpi_initialized() {
  int init = 0, fin = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  return init && !fin;
}

int mpi_rank() {
  if (!mpi_initialized()) return 0;
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int mpi_size() {
  if (!mpi_initialized()) return 1;
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

void mpi_barrier() {
  if (mpi_initialized()) MPI_Barrier(MPI_COMM_WORLD);
}

bool mpi_any(bool flag) {
  if (!mpi_initialized()) return flag;
  int mine = flag ? 1 : 0, any = 0;
  MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_LOR, MPI_COMM_WORLD);
  return any != 0;
}

void at_finalize(std::function<void()> f) { finalizers().push_back(std::move(f)); }

void run_finalizers() {
  auto& f = finalizers();
  while (!f.empty()) {
    auto g = std::move(f.back());
    f.pop_back();
    g();
  }
}

}  // namespace sortflow
