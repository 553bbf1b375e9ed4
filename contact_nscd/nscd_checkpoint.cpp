// Checkpoints of the contact dynamics (core/checkpoint.h): what Grains, ContactDetection,
// GrainSystem and ClusterStepper keep from one step to the next, saved and restored member by
// member under a prefix ("grains/"). One list per class names the members once for both
// directions. Left out on purpose: the solvers' and the position corrector's work buffers
// (filled anew by each solve), the per-thread candidate lists of the detection (cleared at
// each build), the step diagnostics (reset by each step) and what the case builds again
// (settings, laws, obstacles and their drivers, shapes).
#include <stdexcept>

#include "contact_nscd/cluster_stepper.h"
#include "contact_nscd/grain_system.h"

namespace sortflow::nscd {

#define SORTFLOW_CK_PUT(m) ck.put(prefix + #m, m);
#define SORTFLOW_CK_GET(m) ck.get(prefix + #m, m);

#define SORTFLOW_GRAINS_STATE(X)                                                                   \
  X(x)                                                                                             \
  X(v) X(w) X(q) X(radius) X(mass) X(inv_mass) X(inv_inertia) X(material) X(id) X(force) X(torque) \
      X(shape) X(inv_inertia_body) X(revision_) X(n_clusters_) X(index_of_id_)

void Grains::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  ck.put(prefix + "dim", dim_);
  SORTFLOW_GRAINS_STATE(SORTFLOW_CK_PUT)
}

void Grains::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  if (ck.get<int>(prefix + "dim") != dim_)
    throw InputError("checkpoint " + ck.path().string() + ": its grains are not " +
                     std::to_string(dim_) + "D");
  SORTFLOW_GRAINS_STATE(SORTFLOW_CK_GET)
}

#define SORTFLOW_DETECTION_STATE(X) \
  X(x_build_) X(t_build_) X(cell_) X(lo_) X(nc_) X(n_builds_) X(cell_of_) X(start_) X(order_)

void ContactDetection::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  SORTFLOW_DETECTION_STATE(SORTFLOW_CK_PUT)
}

void ContactDetection::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  SORTFLOW_DETECTION_STATE(SORTFLOW_CK_GET)
}

#define SORTFLOW_GRAIN_SYSTEM_STATE(X)                                                          \
  X(t_)                                                                                         \
  X(h_prev_) X(alert_) X(revision_seen_) X(candidates_) X(rows_) X(rolling_) X(refs_)           \
      X(body_offsets_) X(body_rows_) X(old_rows_) X(old_rolling_) X(old_refs_) X(old_offsets_)  \
          X(old_body_rows_) X(old_index_of_id_) X(regions_.region_of_row) X(regions_.n_regions) \
              X(queue_order_) X(v0_) X(w0_) X(p_save_) X(m_save_) X(obstacle_rows_) X(end_gap_) \
                  X(step_dt_)

void GrainSystem::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  grains_.save_state(ck, prefix + "grains/");
  detection_.save_state(ck, prefix + "detection/");
  SORTFLOW_GRAIN_SYSTEM_STATE(SORTFLOW_CK_PUT)
  ck.put(prefix + "n_shapes", static_cast<int>(shapes_.size()));
  ck.put(prefix + "general_path", static_cast<bool>(cluster_));
  if (cluster_) cluster_->save_state(ck, prefix + "general/");
}

void GrainSystem::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  if (ck.get<int>(prefix + "n_shapes") != static_cast<int>(shapes_.size()))
    throw InputError("checkpoint " + ck.path().string() +
                     ": its grain system has another number of shapes");
  grains_.restore_state(ck, prefix + "grains/");
  detection_.restore_state(ck, prefix + "detection/");
  SORTFLOW_GRAIN_SYSTEM_STATE(SORTFLOW_CK_GET)
  cluster_.reset();
  if (ck.get<bool>(prefix + "general_path")) {
    cluster_ = std::make_unique<ClusterStepper>();
    cluster_->restore_state(ck, prefix + "general/");
  }
}

#define SORTFLOW_CLUSTER_STEPPER_STATE(X)                                                    \
  X(member_body_)                                                                            \
  X(member_index_) X(member_start_) X(revision_seen_) X(alert_) X(candidates_) X(rows_)      \
      X(old_rows_) X(row_keys_) X(old_keys_) X(sorted_old_) X(offsets_) X(body_rows_)        \
          X(old_offsets_) X(old_body_rows_) X(obstacle_rows_) X(bodies_) X(free_) X(p_save_) \
              X(m_save_)

void ClusterStepper::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  members_.save_state(ck, prefix + "members/");
  detection_.save_state(ck, prefix + "detection/");
  SORTFLOW_CLUSTER_STEPPER_STATE(SORTFLOW_CK_PUT)
}

void ClusterStepper::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  members_.restore_state(ck, prefix + "members/");
  detection_.restore_state(ck, prefix + "detection/");
  SORTFLOW_CLUSTER_STEPPER_STATE(SORTFLOW_CK_GET)
}

#undef SORTFLOW_CK_PUT
#undef SORTFLOW_CK_GET

}  // namespace sortflow::nscd
