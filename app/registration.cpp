#include "app/registration.h"

namespace sortflow {

void register_all_cases() {
  // One line per case kind; the modules and cases each provide their runner.
}

}  // namespace sortflow
