// The obstacle surfaces for ParaView: <dir>/obstacles.h5 + obstacles.xdmf, one triangulated
// surface per output time, placed where the drivers have moved it (a lifted gate, a
// vibrating feeder; belts and turning pulleys stay where they are).
//
//   mesh triangles   as they are (their vertices moved by their group's driver);
//   plates, walls    their rectangle as two triangles (a plate's half-thickness not drawn);
//   cylinders        the side as 2 x 32 triangles, with caps a fan of 32 on each end;
//   planes           not drawn (they are infinite), nor 2D segments.
// Per vertex: `group`, the obstacle group's index (the order of [obstacles.*] in the case).
// Any runner with a GrainSystem can write it (the grains runner does, every output.interval).
// Like the other time series it survives kill -9 (core/step_files.h): step files in
// obstacles.steps/ while the run goes, consolidated into obstacles.h5 when the writer ends.
// Restarts (docs/RESTART.md): save_state stores the steps written (time, triangle count); the
// resume constructor keeps the checkpoint's steps and appends from there, as core/output.h's
// writers do.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "contact_nscd/obstacles.h"
#include "core/checkpoint.h"
#include "core/step_files.h"

namespace sortflow::cases {

/// The obstacles' surface as triangles at time t: three corners per triangle and the group
/// of each triangle.
struct ObstacleSurface {
  std::vector<std::array<Vec3, 3>> triangles;
  std::vector<int> group;
};
ObstacleSurface obstacle_surface(const nscd::Obstacles& obs, double t);

class ObstacleSurfaceWriter {
 public:
  explicit ObstacleSurfaceWriter(const std::filesystem::path& dir);
  /// A restart: continues the series saved under `prefix` in `ck` (std::runtime_error naming
  /// the file if one of its steps is gone).
  ObstacleSurfaceWriter(const std::filesystem::path& dir, const CheckpointReader& ck,
                        const std::string& prefix);
  /// finish(); an error is reported on stderr (the series then stays in step files).
  ~ObstacleSurfaceWriter();
  ObstacleSurfaceWriter(const ObstacleSurfaceWriter&) = delete;
  ObstacleSurfaceWriter& operator=(const ObstacleSurfaceWriter&) = delete;
  /// Append the surfaces at time t (nothing is written when there are none to draw).
  void write(const nscd::Obstacles& obs, double t);
  /// Consolidates the series into obstacles.h5 (StepFiles::finish); no write() after.
  void finish();
  std::filesystem::path xdmf_path() const { return xdmf_; }
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  /// Whether `ck` holds a series saved under `prefix` (checkpoints written before this writer
  /// had a state do not).
  static bool saved_in(const CheckpointReader& ck, const std::string& prefix) {
    return ck.has(prefix + "times");
  }

 private:
  void write_xdmf() const;
  std::filesystem::path xdmf_;
  std::vector<std::pair<double, std::size_t>> steps_;  ///< time, number of triangles
  StepFiles files_;  ///< after steps_: a restart's files_ keeps steps_.size() steps
};

}  // namespace sortflow::cases
