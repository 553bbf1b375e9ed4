#include "cases/belt_sorter/sorting_metrics.h"

#include <limits>

namespace sortflow::belt_sorter {

namespace {
double ratio(long a, long b) {
  return b > 0 ? double(a) / double(b) : std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

void SortingCounts::add(bool reject, bool deflected, Bin free_bin, bool physical) {
  const Bin b = physical ? free_bin : final_bin(deflected, free_bin);
  (reject ? n_reject : n_accept) += 1;
  if (deflected) (reject ? deflected_reject : deflected_accept) += 1;
  if (b == Bin::missing) {
    ++missing;
  } else if (b == Bin::machine) {
    ++in_machine;
  } else if (reject) {
    (b == Bin::reject ? tn : fp) += 1;
  } else {
    (b == Bin::accept ? tp : fn) += 1;
  }
}

double SortingCounts::tnr() const {
  return ratio(tn, tn + fp);
}
double SortingCounts::tpr() const {
  return ratio(tp, tp + fn);
}
double SortingCounts::not_ejected() const {
  return ratio(n_reject - deflected_reject, n_reject);
}
double SortingCounts::by_catch() const {
  return ratio(deflected_accept, n_accept);
}

}  // namespace sortflow::belt_sorter
