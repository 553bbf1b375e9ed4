#include "cases/belt_sorter/sorter_sinks.h"

#include <cmath>
#include <string>
#include <vector>

#include "core/input_error.h"

namespace sortflow::belt_sorter {

namespace {

/// A CSV file, new or (ck not null) continuing the one saved under `prefix`.
CsvWriter csv(const std::filesystem::path& path, const std::vector<std::string>& columns,
              const CheckpointReader* ck, const std::string& prefix) {
  return ck ? CsvWriter(path, columns, *ck, prefix) : CsvWriter(path, columns);
}

}  // namespace

SorterSinks::SorterSinks(const std::filesystem::path& dir, const BeltMachine& machine,
                         const CheckpointReader* ck, const std::string& files)
    : machine_(machine),
      bins_(csv(dir / "bins.csv",
                {"id", "class", "t", "bin", "x", "y", "z", "vx", "vy", "vz", "mass"}, ck,
                files + "bins/")),
      ledger_(csv(dir / "ledger.csv",
                  {"t", "fed_n", "fed_g", "machine_n", "machine_g", "accept_n", "accept_g",
                   "reject_n", "reject_g", "missing_n", "missing_g", "balance_g"},
                  ck, files + "ledger/")) {}

void SorterSinks::save_state(CheckpointWriter& ck, const std::string& prefix,
                             const std::string& files) const {
  ck.put(prefix + "accept", accept_);
  ck.put(prefix + "reject", reject_);
  ck.put(prefix + "missing", missing_);
  bins_.save_state(ck, files + "bins/");
  ledger_.save_state(ck, files + "ledger/");
}

void SorterSinks::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  ck.get(prefix + "accept", accept_);
  ck.get(prefix + "reject", reject_);
  ck.get(prefix + "missing", missing_);
}

Index SorterSinks::apply(nscd::GrainSystem& sys, double t,
                         const std::function<int(Index)>& class_of) {
  nscd::Grains& g = sys.grains();
  return g.remove_if([&](Index i) {
    const Place p = machine_.place(g.x[i], g.radius[i]);
    if (p == Place::machine) return false;
    const std::string name = machine_.bin_name(p);
    const int bin = name == "accept" ? 0 : name == "reject" ? 1 : -1;
    (bin == 0 ? accept_ : bin == 1 ? reject_ : missing_).add(g.mass[i]);
    bins_.row({double(g.id[i]), double(class_of(g.id[i])), t, double(bin), g.x[i].x(), g.x[i].y(),
               g.x[i].z(), g.v[i].x(), g.v[i].y(), g.v[i].z(), 1e3 * g.mass[i]});
    return true;
  });
}

void SorterSinks::check(const nscd::GrainSystem& sys, double t, const LedgerCounts& fed) {
  const nscd::Grains& g = sys.grains();
  LedgerCounts machine;
  for (Index i = 0; i < g.size(); ++i) machine.add(g.mass[i]);
  const long n_out = machine.n + accept_.n + reject_.n + missing_.n;
  const double m_out = machine.mass + accept_.mass + reject_.mass + missing_.mass;
  const double balance = fed.mass - m_out;
  ledger_.row({t, double(fed.n), 1e3 * fed.mass, double(machine.n), 1e3 * machine.mass,
               double(accept_.n), 1e3 * accept_.mass, double(reject_.n), 1e3 * reject_.mass,
               double(missing_.n), 1e3 * missing_.mass, 1e3 * balance});
  if (n_out != fed.n || std::abs(balance) > 1e-12 * std::max(fed.mass, 1e-30))
    throw RunError("belt_sorter: the mass ledger does not balance at t = " + std::to_string(t) +
                   " s: fed " + std::to_string(fed.n) + " grains, " +
                   std::to_string(1e3 * fed.mass) + " g; accounted for " + std::to_string(n_out) +
                   " grains, " + std::to_string(1e3 * m_out) + " g");
}

}  // namespace sortflow::belt_sorter
