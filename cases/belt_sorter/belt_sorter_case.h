// The optical belt sorter's transport, `case.kind = "belt_sorter"` (docs/CASES.md "belt_sorter"):
// a feed of premixed classes falls onto a slide, slides onto a conveyor belt, is carried to the
// belt's head end, flies off and lands in the accept or reject bin behind a splitter.
//
// A run: the grain scene (materials, [contact.*] pair laws, [shapes.*], extra [obstacles.*];
// contact_nscd/grain_scene.h), the machine (belt_machine.h), the feed (mass_flow_feed.h, or the
// vibrating feeder's batch, vibrating_feed.h); then per
// step of time.dt: the feed inserts what it owes, gravity, GrainSystem::step, the transport metrics
// observe the grains (transport_metrics.h), the sinks record and remove the grains in a bin or
// out of the machine (sorter_sinks.h); at every output.interval the grains (grains.xdmf, with
// members.xdmf for clusters), the tracks and the mass ledger (fed = in machine + binned +
// missing, checked). Keys: `sortflow check CASE --keys`.
//
// Output folder: grains.h5/.xdmf, obstacles.h5/.xdmf (the machine's surfaces at every output,
// the feeder and container where their drivers have them), machine.vtk (the surfaces at
// t = 0), classes.csv (class index,
// name, mass fraction: the class columns of the other files), stream.csv, bins.csv,
// ledger.csv, mass_flow.csv, lateral.csv, neighbour.csv, sections.csv, tracks.csv (t, id,
// class, x, y, z every output.interval), metrics.csv (read by `sortflow sweep`); the plots of
// `sortflow post` (post/plot_belt_sorter.py). --smoke: at most 0.5 s.
// With a valve bar (valves.count > 0) the sorting (sorting.h) observes every step before the
// sinks and adds sorting.csv, sorting_classes.csv, particles.csv, valves.csv and its metrics.csv
// keys at the end.
//
// [checkpoint] (docs/RESTART.md): the grains, the feed, the sinks' ledger, the metrics' running
// sums and every output file's size are saved; `sortflow run CASE --restart` continues the run
// bit for bit (a restart may extend time.end, not change the physics).
#pragma once

namespace sortflow::belt_sorter {

/// Adds runner kind "belt_sorter" to sortflow::case_runners().
void register_belt_sorter_case();

}  // namespace sortflow::belt_sorter
