// How well the sorter sorts (docs/CASES.md §2.8), per prediction model, per class and per run.
//
// Every detected grain ends in a bin: the reject bin if the valves deflected it (ejection.h),
// else the bin of its free flight (accept, reject, missing, or still in the machine at the
// end); with the physical ejection the bin its simulated flight, jets included, reached
// ("deflected" then means its centre entered an open valve's zone). With the reject material as the
// "negatives" (what the valves must eject):
//   TN  reject material in the reject bin     FP  reject material in the accept bin
//   TP  accept material in the accept bin     FN  accept material in the reject bin
//   TNR = TN / (TN + FP)  (reject material correctly deflected)
//   TPR = TP / (TP + FN)  (accept material correctly not deflected)
//   not ejected = reject grains not deflected / reject grains detected
//   by-catch    = accept grains deflected / accept grains detected (falsely co-ejected)
//   missing     = detected grains that left the machine elsewhere (neither in TN + FP nor in
//                 TP + FN, like those still in the machine at the end)
// A rate over an empty set is NaN.
#pragma once

#include <string>
#include <vector>

#include "cases/belt_sorter/detection.h"

namespace sortflow::belt_sorter {

struct SortingCounts {
  long n_reject = 0, n_accept = 0;  ///< detected grains of reject / accept classes
  long deflected_reject = 0, deflected_accept = 0;
  long tn = 0, fp = 0, tp = 0, fn = 0, missing = 0, in_machine = 0;
  /// Counts one grain of a reject (or accept) class, deflected or not, whose free flight
  /// reached `free_bin` (`physical`: the jets acted on the simulated grain, so `free_bin` is
  /// where it really went and a deflection does not move it).
  void add(bool reject, bool deflected, Bin free_bin, bool physical = false);
  double tnr() const;
  double tpr() const;
  double not_ejected() const;
  double by_catch() const;
};

/// The bin a grain ends in: the reject bin if deflected, else its free flight's.
inline Bin final_bin(bool deflected, Bin free_bin) {
  return deflected ? Bin::reject : free_bin;
}

}  // namespace sortflow::belt_sorter
