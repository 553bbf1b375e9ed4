// FluidSolver's checkpoints (fluid_solver.h, core/checkpoint.h): the members a continued
// step() reads, named once for both directions. Rebuilt from the case instead: the mesh's
// geometry, the boundary conditions, the pinned dofs and the PETSc objects.
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/petsc_system.h"

namespace sortflow::fluid {

#define SORTFLOW_FLUID_STATE(X)                                                                  \
  X(x_)                                                                                          \
  X(x_n_) X(x_nm1_) X(phi_) X(phi_n_) X(phidot_) X(hist_) X(force_) X(gamma_) X(nu_t_) X(level_) \
      X(time_) X(dt_prev_) X(n_steps_) X(history_)

void FluidSolver::save_state(CheckpointWriter& ck, const std::string& prefix) {
  ck.put(prefix + "n_dofs", static_cast<long>(x_.size()));
#define SORTFLOW_CK_PUT(m) ck.put(prefix + #m, m);
  SORTFLOW_FLUID_STATE(SORTFLOW_CK_PUT)
#undef SORTFLOW_CK_PUT
  if (sys_) sys_->forget_preconditioner();
}

void FluidSolver::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  if (ck.get<long>(prefix + "n_dofs") != static_cast<long>(x_.size()))
    throw InputError("checkpoint " + ck.path().string() + ": its fluid has " +
                     std::to_string(ck.get<long>(prefix + "n_dofs")) + " unknowns, this mesh " +
                     std::to_string(x_.size()) + " (another mesh?)");
#define SORTFLOW_CK_GET(m) ck.get(prefix + #m, m);
  SORTFLOW_FLUID_STATE(SORTFLOW_CK_GET)
#undef SORTFLOW_CK_GET
}

}  // namespace sortflow::fluid
