#include "app/registration.h"

#include "fluid_fem/fluid_case.h"

namespace sortflow {

void register_all_cases() {
  // One line per case kind; the modules and cases each provide their runner.
  fluid::register_fluid_case();
}

}  // namespace sortflow
