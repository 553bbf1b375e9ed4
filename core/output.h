// Results a user opens in ParaView or a spreadsheet.
//
// XdmfFieldWriter: fluid fields on the mesh, node-centred, as an HDF5 file plus an XDMF
//   temporal collection (0-based connectivity, NumberOfElements always written). The
//   mesh is written once; each output adds one group /step_NNNNNN with its fields.
// XdmfPointWriter: grains as a Polyvertex point cloud in its own HDF5 + XDMF pair; the
//   number of points may change from one output to the next.
// Both survive kill -9 at any moment (core/step_files.h): while a run goes, each output step
// is a file of its own, <basename>.steps/step_NNNNNN.h5 (the mesh in static.h5), closed and
// renamed into place before the .xdmf, rewritten atomically (temporary file + rename), lists
// it; an HDF5 file is never changed once readable. finish() (called by the destructor at the
// end of the run) consolidates the steps into the one file <basename>.h5, with the groups
// /mesh and /step_NNNNNN, and points the .xdmf at it. Read a killed run through its .xdmf.
//
// CsvWriter: a CSV time series with a header line, flushed after each row.
//
// Restarts (core/checkpoint.h): each writer saves what it has written (save_state: the steps
// of a time series, the bytes of a CSV) and its resume constructor reopens the files of an
// interrupted or finished run, drops what was written after the checkpoint (steps beyond its
// count, CSV bytes beyond its size) and appends from there.
#pragma once

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "core/checkpoint.h"
#include "core/mesh.h"
#include "core/step_files.h"
#include "core/types.h"

namespace sortflow {

/// A named field to write: `n_components` values per node/point (1 scalar, 3 vector).
struct FieldView {
  std::string name;
  int n_components = 1;
  const double* data = nullptr;  ///< n_items * n_components values, item-major
};

class XdmfFieldWriter {
 public:
  /// Creates `dir/basename.h5` and `dir/basename.xdmf` (overwriting), writes the mesh.
  XdmfFieldWriter(const std::filesystem::path& dir, const std::string& basename, const Mesh& mesh);
  /// Resumes the series of an interrupted run from the steps saved under `prefix` in `ck`.
  XdmfFieldWriter(const std::filesystem::path& dir, const std::string& basename, const Mesh& mesh,
                  const CheckpointReader& ck, const std::string& prefix);
  /// finish(); an error is reported on stderr (the series then stays in step files).
  ~XdmfFieldWriter();
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  XdmfFieldWriter(const XdmfFieldWriter&) = delete;
  XdmfFieldWriter& operator=(const XdmfFieldWriter&) = delete;

  /// Append one time with nodal fields (each n_nodes * n_components values).
  void write(double time, const std::vector<FieldView>& fields);
  /// The end of the series: consolidated into <basename>.h5 (std::runtime_error if that fails;
  /// the step files and the .xdmf naming them then stay). No write() after.
  void finish();
  std::filesystem::path h5_path() const { return files_.main_path(); }
  std::size_t n_outputs() const { return steps_.size(); }
  std::filesystem::path xdmf_path() const { return xdmf_; }

 private:
  struct Step {
    double time;
    std::string group;
    std::vector<std::pair<std::string, int>> fields;
  };
  void write_xdmf() const;
  void write_mesh(const Mesh& mesh);
  std::filesystem::path xdmf_;
  std::vector<Step> steps_;  ///< (before files_, which a resume sizes from it)
  StepFiles files_;
  int dim_;
  std::size_t n_nodes_, n_cells_;
};

class XdmfPointWriter {
 public:
  XdmfPointWriter(const std::filesystem::path& dir, const std::string& basename);
  /// Resumes the series of an interrupted run from the steps saved under `prefix` in `ck`.
  XdmfPointWriter(const std::filesystem::path& dir, const std::string& basename, const CheckpointReader& ck,
                  const std::string& prefix);
  /// finish(); an error is reported on stderr (the series then stays in step files).
  ~XdmfPointWriter();
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  XdmfPointWriter(const XdmfPointWriter&) = delete;
  XdmfPointWriter& operator=(const XdmfPointWriter&) = delete;
  /// As XdmfFieldWriter::finish.
  void finish();
  std::filesystem::path h5_path() const { return files_.main_path(); }

  /// Append one time: `positions` (3 per point) and per-point fields; `ids` and other
  /// integer data may be passed as doubles.
  void write(double time, const std::vector<Vec3>& positions, const std::vector<FieldView>& fields);
  std::size_t n_outputs() const { return steps_.size(); }
  std::filesystem::path xdmf_path() const { return xdmf_; }

 private:
  struct Step {
    double time;
    std::string group;
    std::size_t n_points;
    std::vector<std::pair<std::string, int>> fields;
  };
  void write_xdmf() const;
  std::filesystem::path xdmf_;
  std::vector<Step> steps_;  ///< (before files_, which a resume sizes from it)
  StepFiles files_;
};

class CsvWriter {
 public:
  CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns);
  /// Resumes the file of an interrupted run: cut back to the size saved under `prefix`.
  CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns, const CheckpointReader& ck,
            const std::string& prefix);
  void row(const std::vector<double>& values);
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  const std::filesystem::path& path() const { return path_; }
  std::size_t n_columns() const { return n_columns_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  std::size_t n_columns_;
  std::uint64_t bytes_ = 0;  ///< file size after the last whole line
};

/// Schedules outputs by simulated time: due(t) is true once per interval.
class OutputClock {
 public:
  explicit OutputClock(double interval, double start = 0.0) : interval_(interval), next_(start) {}
  /// A restart: the next output time saved under `prefix` (the interval may have changed).
  OutputClock(double interval, const CheckpointReader& ck, const std::string& prefix)
      : interval_(interval), next_(ck.get<double>(prefix + "next")) {}
  void save_state(CheckpointWriter& ck, const std::string& prefix) const { ck.put(prefix + "next", next_); }
  /// True if an output is due at time t (then the next one is scheduled).
  bool due(double t, double tol = 1e-12);
  double next() const { return next_; }

 private:
  double interval_, next_;
};

}  // namespace sortflow
