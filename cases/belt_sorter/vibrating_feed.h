// The sorter's vibrating feed (feed.kind = "vibrating", docs/CASES.md "belt_sorter"): a batch of
// the premixed classes in a container standing on a vibrating feeder plate; the container is
// lifted at a set speed, the material runs out under its walls onto the plate, and the plate's
// vibration conveys it to its discharge edge, from which it falls onto the slide.
//
// The plate vibrates along (cos angle, 0, sin angle): d = A(p) sin(2 pi f t) (OscillationDriver),
// with one amplitude A or four corner amplitudes interpolated bilinearly over the plate
// ([A at the back -y corner, front -y, back +y, front +y]). The batch (batch_mass, the classes'
// mass fractions) is placed at t = 0 at random non-overlapping positions in the container
// (MassFlowFeed with the container as inlet, up to 2000 tries per grain): it settles until the lift
// starts. The geometry is built by build_feeder (belt_machine.h).
//
// Keys (unit, default):
//   [feeder]    back_x, end_x (m, -0.2, -0.08: the plate's back end and discharge edge, over the
//               slide), height (m, 0.15: the plate above the belt), wall_height (m, 0.03), angle
//               (deg, 25), frequency (Hz, 50), amplitude (m, 3e-4) or corner_amplitudes (m, 4
//               values), material ("steel")
//   [container] back_x, front_x (m, -0.19, -0.13, on the plate), height (m, 0.1), gap (m, 0.001:
//               above the plate at rest), lift_speed (m/s, 0.01), lift_start (s, 0.3),
//               lift_height (m, 0.02), batch_mass (g, 50), material ("steel")
#pragma once

#include "cases/belt_sorter/belt_machine.h"
#include "cases/belt_sorter/mass_flow_feed.h"
#include "core/case_file.h"
#include "core/case_schema.h"

namespace sortflow::belt_sorter {

void declare_vibrating_feed_keys(CaseSchema& s);
/// The feeder of the case (InputError naming the key: a plate not over the slide, a container
/// off the plate, an unknown material).
FeederGeometry read_feeder(const Case& c, const BeltMachine& m);
/// The inlet of the batch: the container's inside at rest.
FeedInlet batch_inlet(const Case& c, const FeederGeometry& f);
/// The highest point of the feeder's container when lifted (m) and its back end (m).
double feeder_top(const Case& c);
double feeder_back(const Case& c);

}  // namespace sortflow::belt_sorter
