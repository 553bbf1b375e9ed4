// The sorter's sinks and its mass ledger (docs/CASES.md "belt_sorter").
//
// After every step each grain is placed by BeltMachine::place: a grain in a bin is recorded in
// bins.csv and removed, one that has left the machine's region elsewhere is recorded as missing
// and removed, so a long run costs what the grains in the machine cost. The ledger holds
//   fed = in machine + binned (accept + reject) + missing
// for the counts exactly and for the masses to 1e-12 relative (the same grain masses summed in
// different orders: the rounding of a few thousand additions, ~1e-13); check() writes a
// ledger.csv row (t, counts and masses in g) and throws RunError if it does not hold.
//
// bins.csv: id, class (index of [classes.*] in file order), t (s), bin (0 accept, 1 reject,
// -1 missing), x, y, z (m), vx, vy, vz (m/s), mass (g): the state at removal.
//
// Restarts (docs/RESTART.md): the counters are the sinks' state (save_state / restore_state);
// bins.csv and ledger.csv are continued by the constructor given the checkpoint (kept apart, so
// that a run may also take the state and start new files).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "cases/belt_sorter/belt_machine.h"
#include "contact_nscd/grain_system.h"
#include "core/checkpoint.h"
#include "core/output.h"

namespace sortflow::belt_sorter {

struct LedgerCounts {
  long n = 0;
  double mass = 0;  ///< kg
  void add(double m) {
    ++n;
    mass += m;
  }
};

class SorterSinks {
 public:
  /// ck: a restart's checkpoint, whose bins.csv and ledger.csv (saved under `files`) are
  /// continued; null: new files.
  SorterSinks(const std::filesystem::path& dir, const BeltMachine& machine,
              const CheckpointReader* ck = nullptr, const std::string& files = "");
  /// Records and removes the grains in a bin or out of the machine at time t (s); `class_of`
  /// maps a grain id to its class. Returns how many were removed.
  Index apply(nscd::GrainSystem& sys, double t, const std::function<int(Index)>& class_of);
  /// The ledger at time t against what the feed made (`fed`); RunError if it does not balance.
  void check(const nscd::GrainSystem& sys, double t, const LedgerCounts& fed);
  const LedgerCounts& accept() const { return accept_; }
  const LedgerCounts& reject() const { return reject_; }
  const LedgerCounts& missing() const { return missing_; }
  /// The counters under `prefix`, the files' sizes under `files`.
  void save_state(CheckpointWriter& ck, const std::string& prefix, const std::string& files) const;
  /// The counters saved by save_state.
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  const BeltMachine& machine_;
  CsvWriter bins_, ledger_;
  LedgerCounts accept_, reject_, missing_;
};

}  // namespace sortflow::belt_sorter
