// Registers every case runner with core's registry: one line per case kind.
#pragma once

namespace sortflow {
void register_all_cases();
}
