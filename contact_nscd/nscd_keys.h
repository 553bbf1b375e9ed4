// The NSCD solver keys of a case file (NscdSettings), declared and read in one place for the
// three runners that advance grains: the grains runner under [nscd], the coupled and jig
// runners under [grains]. Only the defaults differ (NscdKeyDefaults).
//
// Keys (prefix "nscd." or "grains."; unit, default of the grains / coupled / jig runner):
//   tol                  interpenetration tolerance (m; 1e-6 / 1e-6 / 1e-5)
//   slop                 held overlap as a fraction of tol ([0, 0.9]; 0.5 / 0 / 0)
//   requeue              requeue threshold as a fraction of the tolerance ([0.05, 1]; 0.2 / 1 / 1)
//   check_friction       accept a solve only when the Coulomb law holds too (true)
//   overlap_correction   "velocity" | "position" (position / velocity / velocity)
//   n_min                minimum sub-steps per step (1)
//   max_pops_per_contact work budget per sub-step (400 / 100 / 100)
//   solver               a name of contact_solvers() (queue)
//   threads              OpenMP threads, 0: all cores (0 / 1 / 0)
//   parallel_solve       "serial" | "regions": the contact solve on one thread, or by
//                        `regions` spatial regions from kParallelSolveRows rows on (regions /
//                        serial / serial)
//   regions              number of regions of the "regions" solve (2; 0: one per thread); the
//                        answer depends on it, never on the thread count
//   max_splits, alert    (with `splits_and_alert`: the grains runner) step splittings before
//                        a warning (3), alert distance (m, 0: r_min / 4)
// See NscdSettings (grain_system.h) for what each one does.
#pragma once

#include <string>

#include "contact_nscd/grain_system.h"
#include "core/case_file.h"
#include "core/case_schema.h"

namespace sortflow::nscd {

/// The fewest contact rows for which parallel_solve = "regions" splits the solve: below it
/// the serial queue is faster (a 1,200-grain pile, 4,300 rows: 0.54 against 1.18 s per
/// simulated second on 2 threads; 3,000 grains, 11,000 rows: 0.98 against 1.05).
inline constexpr Index kParallelSolveRows = 8192;

struct NscdKeyDefaults {
  double tol = 1e-6;
  double slop = 0.0;
  double requeue = 1.0;
  std::string overlap_correction = "velocity";
  double max_pops_per_contact = 100.0;
  int threads = 1;
  std::string parallel_solve = "serial";
  bool splits_and_alert = false;  ///< also declare max_splits and alert

  /// Grains in a fluid (the coupled runner; the jig starts from these).
  static NscdKeyDefaults immersed() { return {}; }
  /// Dry runs (the grains runner): a held overlap and the position correction so that a
  /// pile comes to rest, a larger budget, all cores and the region solve.
  static NscdKeyDefaults dry() {
    NscdKeyDefaults d;
    d.slop = 0.5;
    d.requeue = 0.2;
    d.overlap_correction = "position";
    d.max_pops_per_contact = 400.0;
    d.threads = 0;
    d.parallel_solve = "regions";
    d.splits_and_alert = true;
    return d;
  }
};

/// Declare the keys under `prefix` ("nscd." or "grains.").
void declare_nscd_keys(CaseSchema& s, const std::string& prefix, const NscdKeyDefaults& d);
/// Read them back (the ones declared with the same `splits_and_alert`).
NscdSettings read_nscd_keys(const Case& c, const std::string& prefix, bool splits_and_alert);

}  // namespace sortflow::nscd
