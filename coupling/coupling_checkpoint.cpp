// Checkpoints of the coupling (core/checkpoint.h): what CoupledSolver and PorosityProjection
// keep between two coupled steps, named once for both directions.
#include "coupling/coupled_solver.h"
#include "coupling/porosity_projection.h"

namespace sortflow::coupling {

#define SORTFLOW_CK_PUT(m) ck.put(prefix + #m, m);
#define SORTFLOW_CK_GET(m) ck.get(prefix + #m, m);

#define SORTFLOW_PROJECTION_STATE(X) \
  X(loc_) X(cell_of_id_) X(n_outside_) X(n_clamped_) X(solid_volume_)

void PorosityProjection::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  SORTFLOW_PROJECTION_STATE(SORTFLOW_CK_PUT)
}

void PorosityProjection::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  SORTFLOW_PROJECTION_STATE(SORTFLOW_CK_GET)
}

#define SORTFLOW_COUPLED_STATE(X)                                                                \
  X(phi_)                                                                                        \
  X(phi_old_) X(gamma_eff_) X(v_pred_) X(fluid_force_) X(drag_force_) X(reaction_) X(force_ids_) \
      X(time_) X(n_steps_)

void CoupledSolver::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  SORTFLOW_COUPLED_STATE(SORTFLOW_CK_PUT)
  projection_.save_state(ck, prefix + "projection/");
  ck.put(prefix + "has_members", members_ != nullptr);
  if (members_) members_->save_state(ck, prefix + "members/");
}

void CoupledSolver::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  SORTFLOW_COUPLED_STATE(SORTFLOW_CK_GET)
  projection_.restore_state(ck, prefix + "projection/");
  members_.reset();
  if (ck.get<bool>(prefix + "has_members")) {
    members_ = std::make_unique<PorosityProjection>(mesh_, locator_, settings_.porosity_floor,
                                                    settings_.sphere_equivalent);
    members_->restore_state(ck, prefix + "members/");
  }
}

#undef SORTFLOW_CK_PUT
#undef SORTFLOW_CK_GET

}  // namespace sortflow::coupling
