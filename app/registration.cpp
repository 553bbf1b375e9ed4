#include "app/registration.h"

#include "cases/jig/jig_case.h"
#include "contact_nscd/grains_case.h"
#include "coupling/coupled_case.h"
#include "fluid_fem/fluid_case.h"

namespace sortflow {

void register_all_cases() {
  // One line per case kind; the modules and cases each provide their runner.
  fluid::register_fluid_case();
  jig::register_jig_case();
  coupling::register_coupled_case();
  nscd::register_grains_case();
}

}  // namespace sortflow
