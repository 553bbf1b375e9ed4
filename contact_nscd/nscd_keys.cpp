#include "contact_nscd/nscd_keys.h"

namespace sortflow::nscd {

void declare_nscd_keys(CaseSchema& s, const std::string& prefix, const NscdKeyDefaults& d) {
  const std::string& p = prefix;
  s.add(p + "tol").real().positive().def(d.tol).unit("m").doc("NSCD interpenetration tolerance");
  s.add(p + "slop").real().range(0, 0.9).def(d.slop).doc(
      "held overlap, fraction of tol (0: push every overlap out)");
  s.add(p + "requeue").real().range(0.05, 1).def(d.requeue).doc(
      "requeue threshold, fraction of the tolerance");
  s.add(p + "check_friction").boolean().def_bool(true).doc(
      "accept a solve only when the Coulomb law holds to tol/h too");
  s.add(p + "overlap_correction").string().choices({"velocity", "position"}).def_str(
      d.overlap_correction).doc(
      "remove the overlaps beyond the slop in the velocity solve or in the positions after it");
  s.add(p + "n_min").integer().min(1).def_int(1).doc("minimum grain sub-steps per step");
  s.add(p + "max_pops_per_contact").real().positive().def(d.max_pops_per_contact).doc(
      "work budget per sub-step");
  s.add(p + "solver").string().choices(contact_solvers().names()).def_str("queue").doc(
      "contact solver");
  s.add(p + "threads").integer().non_negative().def_int(d.threads).doc(
      "OpenMP threads (0: all cores)");
  s.add(p + "parallel_solve").string().choices({"serial", "regions"}).def_str(d.parallel_solve).doc(
      "contact solve on one thread, or by spatial regions (from 8,192 rows)");
  s.add(p + "regions").integer().non_negative().def_int(2).doc(
      "regions of parallel_solve = \"regions\" (0: one per thread, 1: serial); the answer "
      "depends on it, not on the threads");
  if (d.splits_and_alert) {
    s.add(p + "max_splits").integer().non_negative().def_int(3).doc(
        "step splittings before a warning");
    s.add(p + "alert").real().non_negative().def(0.0).unit("m").doc("alert distance (0: r_min / 4)");
  }
}

NscdSettings read_nscd_keys(const Case& c, const std::string& prefix, bool splits_and_alert) {
  const std::string& p = prefix;
  NscdSettings ns;
  ns.tol = c.real(p + "tol");
  ns.slop = c.real(p + "slop");
  ns.requeue = c.real(p + "requeue");
  ns.check_friction = c.boolean(p + "check_friction");
  ns.overlap_correction = c.string(p + "overlap_correction");
  ns.n_min = static_cast<int>(c.integer(p + "n_min"));
  ns.max_pops_per_contact = c.real(p + "max_pops_per_contact");
  ns.solver = c.string(p + "solver");
  ns.n_threads = static_cast<int>(c.integer(p + "threads"));
  if (c.string(p + "parallel_solve") == "regions") ns.min_rows_parallel = kParallelSolveRows;
  ns.n_regions = static_cast<int>(c.integer(p + "regions"));
  if (splits_and_alert) {
    ns.max_splits = static_cast<int>(c.integer(p + "max_splits"));
    ns.alert = c.real(p + "alert");
  }
  return ns;
}

}  // namespace sortflow::nscd
