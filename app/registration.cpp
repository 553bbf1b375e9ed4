#include "app/registration.h"

#include "cases/belt_sorter/belt_sorter_case.h"
#include "cases/coupled/coupled_case.h"
#include "cases/fluid/fluid_case.h"
#include "cases/grains/grains_case.h"
#include "cases/jig/jig_case.h"

namespace sortflow {

void register_all_cases() {
  // One line per case kind; each case (cases/<kind>/) provides its runner.
  cases::register_fluid_case();
  jig::register_jig_case();
  cases::register_coupled_case();
  cases::register_grains_case();
  belt_sorter::register_belt_sorter_case();
}

}  // namespace sortflow
