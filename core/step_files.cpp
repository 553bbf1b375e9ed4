#include "core/step_files.h"

#include <hdf5.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <thread>

namespace sortflow {

namespace {

namespace fs = std::filesystem;

constexpr const char* kStatic = "static.h5";

/// SORTFLOW_TEST_OUTPUT_PAUSE_MS (tests only, tests/system/test_restart.py): a pause of this
/// many milliseconds between the HDF5 calls of every output write, so that a test's kill
/// lands inside one. Read once; unset or 0: no pause.
void test_pause() {
  static const int ms = [] {
    const char* v = std::getenv("SORTFLOW_TEST_OUTPUT_PAUSE_MS");
    return v ? std::atoi(v) : 0;
  }();
  if (ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(ms));
}

/// An HDF5 file handle closed on scope exit (close() to see the status).
class File {
 public:
  explicit File(hid_t id) : id_(id) {}
  ~File() {
    if (id_ >= 0) H5Fclose(id_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  hid_t id() const { return id_; }
  void close(const fs::path& p) {
    const herr_t st = H5Fclose(id_);
    id_ = -1;
    if (st < 0) throw std::runtime_error("HDF5: cannot close " + p.string() + " (the disk may be full)");
  }

 private:
  hid_t id_;
};

hid_t create(const fs::path& p) {
  const hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot create HDF5 file " + p.string());
  return f;
}

fs::path with_suffix(fs::path p, const char* suffix) {
  p += suffix;
  return p;
}

/// Copies every object at the root of `src` to the root of `dst`.
void copy_root(hid_t src, hid_t dst, const fs::path& from) {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->push_back(name);
    return 0;
  };
  if (H5Literate(src, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names) < 0)
    throw std::runtime_error("HDF5: cannot list " + from.string());
  for (const auto& n : names)
    if (H5Ocopy(src, n.c_str(), dst, n.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0)
      throw std::runtime_error("HDF5: cannot copy /" + n + " of " + from.string());
}

}  // namespace

std::string StepFiles::group_name(std::size_t k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "step_%06zu", k);
  return buf;
}

StepFiles::StepFiles(const fs::path& dir, const std::string& basename)
    : dir_(dir), steps_(dir / (basename + ".steps")), main_(dir / (basename + ".h5")), basename_(basename) {
  fs::create_directories(dir_);
  fs::remove_all(steps_);
  fs::remove(main_);
  fs::remove(with_suffix(main_, ".tmp"));
  fs::create_directories(steps_);
}

StepFiles::StepFiles(const fs::path& dir, const std::string& basename, std::size_t n_kept)
    : dir_(dir), steps_(dir / (basename + ".steps")), main_(dir / (basename + ".h5")), basename_(basename) {
  fs::create_directories(steps_);
  fs::remove(with_suffix(main_, ".tmp"));
  // What a killed run left beyond the checkpoint: later steps, temporaries.
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(steps_)) {
    const std::string n = e.path().filename().string();
    std::size_t k = 0;
    char tail[8] = {};
    const bool step = std::sscanf(n.c_str(), "step_%zu.%7s", &k, tail) == 2 && std::string(tail) == "h5" &&
                      n == group_name(k) + ".h5";
    if (n != kStatic && (!step || k >= n_kept)) stale.push_back(e.path());
  }
  for (const auto& p : stale) fs::remove(p);
  has_static_ = fs::exists(steps_ / kStatic);
  in_main_.assign(n_kept, 0);
  hid_t main = -1;
  for (std::size_t k = 0; k < n_kept; ++k) {
    if (fs::exists(steps_ / (group_name(k) + ".h5"))) continue;
    if (main < 0) {
      main = fs::exists(main_) ? H5Fopen(main_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT) : -1;
      if (main < 0)
        throw std::runtime_error("cannot continue the series " + (dir_ / basename_).string() + ": step " +
                                 std::to_string(k) + " is neither in " + steps_.string() + " nor in " +
                                 main_.string() + " (missing or damaged)");
    }
    if (H5Lexists(main, group_name(k).c_str(), H5P_DEFAULT) <= 0) {
      H5Fclose(main);
      throw std::runtime_error("cannot continue the series " + (dir_ / basename_).string() + ": step " +
                               std::to_string(k) + " is neither in " + steps_.string() + " nor in " + main_.string());
    }
    in_main_[k] = 1;
  }
  if (main >= 0) H5Fclose(main);
}

void StepFiles::write_static(const std::function<void(long)>& fill) {
  const fs::path final_path = steps_ / kStatic, tmp = with_suffix(final_path, ".tmp");
  File f(create(tmp));
  fill(static_cast<long>(f.id()));
  f.close(tmp);
  fs::rename(tmp, final_path);
  has_static_ = true;
}

void StepFiles::write_step(std::size_t k, const std::function<void(long)>& fill) {
  if (finished_) throw std::logic_error("StepFiles " + main_.string() + ": a step written after finish()");
  if (k != in_main_.size())
    throw std::logic_error("StepFiles " + main_.string() + ": step " + std::to_string(k) + " written after " +
                           std::to_string(in_main_.size()));
  const std::string g = group_name(k);
  const fs::path final_path = steps_ / (g + ".h5"), tmp = with_suffix(final_path, ".tmp");
  File f(create(tmp));
  test_pause();
  const hid_t group = H5Gcreate2(f.id(), g.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (group < 0) throw std::runtime_error("HDF5: cannot create group " + g + " in " + tmp.string());
  try {
    fill(static_cast<long>(group));
  } catch (...) {
    H5Gclose(group);
    throw;
  }
  H5Gclose(group);
  test_pause();
  f.close(tmp);
  test_pause();
  fs::rename(tmp, final_path);
  in_main_.push_back(0);
}

/// The consolidated file needs about the size of the step files (and of the old file when a
/// continued run copies steps from it): refused, before anything is written, when the folder
/// has less than twice that plus 1 MiB free (HDF5 1.10 does not survive a write that fails for
/// lack of space, see core/output.cpp).
void StepFiles::ensure_room_for_copy() const {
  std::uintmax_t bytes = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(steps_, ec)) bytes += e.is_regular_file(ec) ? e.file_size(ec) : 0;
  for (char m : in_main_)
    if (m) {
      bytes += fs::file_size(main_, ec);
      break;
    }
  const auto info = fs::space(dir_, ec);
  if (!ec && info.available < 2 * bytes + (std::uintmax_t(1) << 20))
    throw std::runtime_error("output folder " + dir_.string() + " is full: " + std::to_string(info.available) +
                             " bytes free, consolidating needs about " + std::to_string(bytes));
}

std::string StepFiles::step_file(std::size_t k) const {
  if (finished_ || in_main_.at(k)) return main_.filename().string();
  return (steps_.filename() / (group_name(k) + ".h5")).string();
}

std::string StepFiles::static_file() const {
  if (finished_ || !has_static_) return main_.filename().string();
  return (steps_.filename() / kStatic).string();
}

void StepFiles::finish(const std::function<void()>& write_index) {
  if (finished_) return;
  const fs::path tmp = with_suffix(main_, ".tmp");
  ensure_room_for_copy();
  try {
    File out(create(tmp));
    auto copy = [&](const fs::path& from, hid_t src, const std::string& g) {
      if (src < 0) throw std::runtime_error("cannot open " + from.string());
      if (H5Ocopy(src, g.c_str(), out.id(), g.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0)
        throw std::runtime_error("HDF5: cannot copy " + g + " of " + from.string());
    };
    if (has_static_) {
      File s(H5Fopen((steps_ / kStatic).c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
      if (s.id() < 0) throw std::runtime_error("cannot open " + (steps_ / kStatic).string());
      copy_root(s.id(), out.id(), steps_ / kStatic);
    }
    std::unique_ptr<File> main;  // the consolidated file of a continued run, opened when needed
    for (std::size_t k = 0; k < in_main_.size(); ++k) {
      const std::string g = group_name(k);
      if (in_main_[k]) {
        if (!main) main = std::make_unique<File>(H5Fopen(main_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
        copy(main_, main->id(), g);
      } else {
        const fs::path p = steps_ / (g + ".h5");
        File s(H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
        copy(p, s.id(), g);
      }
    }
    test_pause();
    out.close(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, main_);
  finished_ = true;
  test_pause();
  write_index();
  test_pause();
  fs::remove_all(steps_);
}

}  // namespace sortflow
