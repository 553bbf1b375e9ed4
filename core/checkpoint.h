// Checkpoints: the whole state of a run in one file, so that `sortflow run CASE --restart`
// continues it bit for bit (docs/RESTART.md).
//
// A checkpoint is a set of named binary sections ("grains/x", "fluid/x_n", "run/step"), each
// the raw bytes of a value, a vector of trivially copyable items, or a text. The library
// classes save and restore their own state through CheckpointWriter / CheckpointReader
// (GrainSystem::save_state, FluidSolver::save_state, CoupledSolver::save_state, the output
// writers); fluid_fem and contact_nscd only know this file, never each other.
//
// Why not HDF5: the state is mostly arrays of small structs (contact rows, row keys,
// quaternions) that are needed byte for byte, which HDF5 would hold as opaque blobs anyway;
// a plain file is written with one write + fsync + rename (an HDF5 file killed while it is
// written may be unreadable), and its checksums tell a torn or corrupt file from a good one.
// The format is for restarts with the same build on the same machine, not an archive.
//
// File layout (little-endian, as the machine writes it):
//   "SFCKPT01"                         8 bytes, magic and format version
//   u64 n_sections
//   n_sections times: u32 name length, name, u64 size, u64 FNV-1a of the data, data
//   u64 FNV-1a of everything before, "SFCKEND1"
// A file whose magic, sizes or checksums do not match is refused (InputError naming it).
//
// Checkpoint keys every runner has ([checkpoint], declare_checkpoint_keys):
//   every_steps         steps between two checkpoints (-, 0 = never, >= 0)
//   every_wall_seconds  wall time between two checkpoints (s, 0 = never, >= 0); the steps it
//                       picks depend on the machine's speed
//   keep                checkpoints kept in <output>/checkpoints, the oldest removed (-, 2, >= 1)
// With either criterion set, the last step of a run is checkpointed too (a restart can then
// extend the run: a larger time.end or jig.cycles).
#pragma once

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "core/case_file.h"
#include "core/case_schema.h"

namespace sortflow {

/// What a section may hold as raw bytes: plain values and structs of them (Eigen fixed-size
/// vectors and quaternions included), no pointers.
template <class T>
concept CheckpointPod = std::is_trivially_destructible_v<T> && !std::is_pointer_v<T>;

class CheckpointWriter {
 public:
  /// A section of n raw bytes; std::logic_error if `name` is already there.
  void put_bytes(const std::string& name, const void* data, std::size_t n);
  template <CheckpointPod T>
  void put(const std::string& name, const T& value) {
    put_bytes(name, &value, sizeof(T));
  }
  template <CheckpointPod T>
  void put(const std::string& name, const std::vector<T>& values) {
    put_bytes(name, values.data(), values.size() * sizeof(T));
  }
  void put(const std::string& name, const std::string& text) {
    put_bytes(name, text.data(), text.size());
  }
  /// Writes the file atomically: <file>.tmp, fsync, rename over `file`, fsync of the folder.
  /// std::runtime_error with the path if it cannot (the temporary file is removed).
  void write(const std::filesystem::path& file) const;
  std::size_t n_bytes() const;

 private:
  std::map<std::string, std::string> sections_;
};

class CheckpointReader {
 public:
  /// Reads and verifies `file`; InputError naming it when it is missing, torn or corrupt.
  explicit CheckpointReader(const std::filesystem::path& file);
  const std::filesystem::path& path() const { return path_; }
  bool has(const std::string& name) const { return sections_.count(name) > 0; }
  /// The raw bytes of a section; InputError naming the file and section if it has none.
  const std::string& bytes(const std::string& name) const;
  template <CheckpointPod T>
  void get(const std::string& name, T& value) const {
    const std::string& b = sized(name, sizeof(T), true);
    std::memcpy(static_cast<void*>(&value), b.data(), sizeof(T));
  }
  template <CheckpointPod T>
  T get(const std::string& name) const {
    T v{};
    get(name, v);
    return v;
  }
  template <CheckpointPod T>
  void get(const std::string& name, std::vector<T>& values) const {
    const std::string& b = sized(name, sizeof(T), false);
    values.resize(b.size() / sizeof(T));
    if (!b.empty()) std::memcpy(static_cast<void*>(values.data()), b.data(), b.size());
  }
  void get(const std::string& name, std::string& text) const { text = bytes(name); }
  std::string text(const std::string& name) const { return bytes(name); }

 private:
  /// The section, checked to hold one item of `size` bytes (exact) or a whole number of them.
  const std::string& sized(const std::string& name, std::size_t size, bool exact) const;
  std::filesystem::path path_;
  std::map<std::string, std::string> sections_;
};

/// The [checkpoint] keys (see the header comment).
void declare_checkpoint_keys(CaseSchema& schema);

struct CheckpointSettings {
  long every_steps = 0;
  double every_wall_seconds = 0.0;
  int keep = 2;
  bool enabled() const { return every_steps > 0 || every_wall_seconds > 0; }
};
CheckpointSettings checkpoint_settings(const Case& c);

/// When a run writes its checkpoints and where: <out_dir>/checkpoints/step_<step>.ckpt, the
/// `keep` newest kept. Every rank calls due() (the wall-time criterion is agreed between the
/// ranks); write() writes on rank 0 only.
class CheckpointSchedule {
 public:
  CheckpointSchedule(const Case& c, const std::filesystem::path& out_dir);
  bool enabled() const { return settings_.enabled(); }
  /// Whether a checkpoint is due after step `step` (`last`: the run's last step).
  bool due(long step, bool last);
  /// Writes the checkpoint of step `step` (rank 0) and removes the oldest beyond `keep`.
  void write(const CheckpointWriter& w, long step);
  /// The checkpoint folder of a run folder.
  static std::filesystem::path folder(const std::filesystem::path& out_dir) {
    return out_dir / "checkpoints";
  }

 private:
  CheckpointSettings settings_;
  std::filesystem::path dir_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// The newest checkpoint (highest step) in <out_dir>/checkpoints, or "" when there is none.
std::filesystem::path newest_checkpoint(const std::filesystem::path& out_dir);

/// The keys every restart may change: the end of the run and its outputs' pacing, not the
/// physics (time.end, output.interval, output.log_every, output.dir, case.name,
/// case.description, checkpoint.*).
const std::vector<std::string>& restart_free_keys();

/// Refuses (InputError listing every key, naming the checkpoint) a restart whose resolved case
/// differs from the one stored in the checkpoint in any key but restart_free_keys() and the
/// case kind's own `also_free` (CaseRunner::restart_free_keys, e.g. the jig's jig.cycles).
void check_restart_case(const std::string& stored_resolved, const std::string& new_resolved,
                        const std::filesystem::path& checkpoint,
                        const std::vector<std::string>& also_free = {});

/// Section names of the case and the run mode every checkpoint carries.
inline constexpr const char* kCheckpointCase = "case/resolved";
inline constexpr const char* kCheckpointSmoke = "case/smoke";

}  // namespace sortflow
