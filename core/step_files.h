// StepFiles: the HDF5 side of a time series of output steps (XdmfFieldWriter, XdmfPointWriter,
// the obstacle surfaces), written so that a kill -9 at any moment leaves every step its index
// (the XDMF) lists readable.
//
// Why not one file appended to: adding a group to an HDF5 file rewrites metadata already on
// disk in place (the root group's B-tree and local heap, free-space records, the superblock's
// end-of-file address), in several writes. A process killed between them leaves a file whose
// earlier, complete groups may no longer open ("free block size is zero?"); flushing after each
// step cannot prevent it, since the damage is done by the next step's write. HDF5's SWMR mode
// keeps a file consistent only while datasets are appended to, not when groups are created.
// So here no HDF5 file is modified once it can be read:
//
//   while running  step k is its own file <basename>.steps/step_<k>.h5 (one group step_<k>,
//                  k with 6 digits), written as step_<k>.h5.tmp, closed and renamed into place
//                  (rename(2) is atomic: the name holds the whole file or nothing). Static data
//                  (a mesh) likewise in <basename>.steps/static.h5. The caller rewrites its
//                  index after the rename, so the index names only whole files.
//   at the end     finish() (the writers call it from their destructors) copies the static groups and then every step
//                  group into <basename>.h5.tmp, renames it to <basename>.h5, lets the caller
//                  point its index at it, and only then removes <basename>.steps/. A kill
//                  between any two of these leaves the step files, <basename>.h5, or both,
//                  each holding every listed step: the finished layout is one file per series,
//                  as users and post/ know it.
//   restart        the resume constructor keeps steps 0..n-1 (n: the checkpoint's count): step
//                  k is read from its step file if there is one, else from <basename>.h5 (a
//                  finished, consolidated run being continued; that file is then only read,
//                  and replaced by the next consolidation). Step files k >= n (written after
//                  the checkpoint) and temporaries are removed.
//
// A kill -9 loses no data the system has been given, so no fsync is made: the output survives
// the process, not the machine (checkpoints are synced, core/checkpoint.h). Cost per step: one
// file created and closed, one rename; at the end one copy of the series (docs/RESTART.md).
//
// File handles are HDF5 hid_t values passed as long, so that this header does not need hdf5.h.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace sortflow {

class StepFiles {
 public:
  /// A new series: removes <dir>/<basename>.h5 and <dir>/<basename>.steps/ of an earlier run.
  StepFiles(const std::filesystem::path& dir, const std::string& basename);
  /// Continues the series of an interrupted or finished run with its first `n_kept` steps;
  /// std::runtime_error naming the file if one of them is in neither place.
  StepFiles(const std::filesystem::path& dir, const std::string& basename, std::size_t n_kept);
  StepFiles(const StepFiles&) = delete;
  StepFiles& operator=(const StepFiles&) = delete;

  /// The static data: `fill(file)` creates its groups at the root of static.h5.
  void write_static(const std::function<void(long file)>& fill);
  /// Step `k` (= the number of steps so far): `fill(group)` writes the datasets of the group
  /// step_<k> in the step's own file. The step is whole on disk when this returns.
  void write_step(std::size_t k, const std::function<void(long group)>& fill);
  std::size_t n_steps() const { return in_main_.size(); }

  /// The file holding step k / the static data, relative to dir (for the index).
  std::string step_file(std::size_t k) const;
  std::string static_file() const;
  static std::string group_name(std::size_t k);
  /// The series' single file, <dir>/<basename>.h5 (complete after finish()).
  std::filesystem::path main_path() const { return main_; }

  /// Consolidates the steps into <basename>.h5 (see the header comment). `write_index` is
  /// called once the file is in place, before the step files go; it sees step_file(k) ==
  /// "<basename>.h5". No step may be written after. Throws std::runtime_error (the step files
  /// then stay, and the index still names them).
  void finish(const std::function<void()>& write_index);
  bool finished() const { return finished_; }

 private:
  void ensure_room_for_copy() const;
  std::filesystem::path dir_, steps_, main_;
  std::string basename_;
  bool has_static_ = false, finished_ = false;
  std::vector<char> in_main_;  ///< per step: held by <basename>.h5 (not by a step file)
};

}  // namespace sortflow
