#include "core/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "core/input_error.h"
#include "core/parallel.h"

namespace sortflow {

namespace {

constexpr char kMagic[9] = "SFCKPT01";
constexpr char kEnd[9] = "SFCKEND1";

/// FNV-1a, 64 bits, continued from `h`.
std::uint64_t fnv1a(const char* data, std::size_t n, std::uint64_t h = 14695981039346656037ull) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <class T>
void append(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

/// Writes all of `data` to the descriptor; false on a short write.
bool write_all(int fd, const char* data, std::size_t n) {
  while (n > 0) {
    const ssize_t k = ::write(fd, data, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    data += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

/// fsync of a folder, so that a rename in it is on disk.
void sync_folder(const std::filesystem::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

/// Reads from a byte buffer, refusing to run past its end.
class Cursor {
 public:
  Cursor(const std::string& buf, const std::filesystem::path& file) : buf_(buf), file_(file) {}
  template <class T>
  T take() {
    T v;
    std::memcpy(&v, need(sizeof(T)), sizeof(T));
    return v;
  }
  std::string take_bytes(std::size_t n) { return std::string(need(n), n); }
  std::size_t position() const { return pos_; }

 private:
  const char* need(std::size_t n) {
    if (n > buf_.size() - pos_)
      throw InputError("checkpoint " + file_.string() + " is truncated (torn or not a checkpoint)");
    const char* p = buf_.data() + pos_;
    pos_ += n;
    return p;
  }
  const std::string& buf_;
  const std::filesystem::path& file_;
  std::size_t pos_ = 0;
};

/// The dotted keys of a resolved case and their values as TOML text.
std::map<std::string, std::string> flatten(const std::string& resolved) {
  std::map<std::string, std::string> out;
  const toml::table t = toml::parse(resolved);
  auto walk = [&](auto&& self, const toml::table& tab, const std::string& prefix) -> void {
    for (const auto& [k, node] : tab) {
      const std::string key =
          prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (const toml::table* sub = node.as_table()) {
        self(self, *sub, key);
        continue;
      }
      std::ostringstream os;
      node.visit([&](const auto& v) { os << toml::toml_formatter(v); });
      out[key] = os.str();
    }
  };
  walk(walk, t, "");
  return out;
}

bool restart_may_change(const std::string& key, const std::vector<std::string>& also_free) {
  for (const auto* list : {&restart_free_keys(), &also_free})
    for (const std::string& f : *list)
      if (f.back() == '.' ? key.rfind(f, 0) == 0 : key == f) return true;
  return false;
}

/// The step of a checkpoint file name step_<digits>.ckpt, or -1.
long step_of(const std::filesystem::path& p) {
  const std::string n = p.filename().string();
  if (n.rfind("step_", 0) != 0 || p.extension() != ".ckpt") return -1;
  const std::string digits = n.substr(5, n.size() - 5 - 5);
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) return -1;
  return std::stol(digits);
}

/// The checkpoints of a folder, oldest first.
std::vector<std::pair<long, std::filesystem::path>> checkpoints_in(
    const std::filesystem::path& dir) {
  std::vector<std::pair<long, std::filesystem::path>> out;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const long s = step_of(e.path());
    if (s >= 0) out.emplace_back(s, e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

void CheckpointWriter::put_bytes(const std::string& name, const void* data, std::size_t n) {
  if (sections_.count(name))
    throw std::logic_error("CheckpointWriter: section " + name + " written twice");
  sections_[name] = n ? std::string(static_cast<const char*>(data), n) : std::string();
}

std::size_t CheckpointWriter::n_bytes() const {
  std::size_t n = 0;
  for (const auto& [k, v] : sections_) n += k.size() + v.size() + 20;
  return n + 32;
}

void CheckpointWriter::write(const std::filesystem::path& file) const {
  std::string buf(kMagic, 8);
  buf.reserve(n_bytes());
  append(buf, static_cast<std::uint64_t>(sections_.size()));
  for (const auto& [name, data] : sections_) {
    append(buf, static_cast<std::uint32_t>(name.size()));
    buf += name;
    append(buf, static_cast<std::uint64_t>(data.size()));
    append(buf, fnv1a(data.data(), data.size()));
    buf += data;
  }
  append(buf, fnv1a(buf.data(), buf.size()));
  buf.append(kEnd, 8);
  std::filesystem::path tmp = file;
  tmp += ".tmp";
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0)
    throw std::runtime_error("cannot write checkpoint " + tmp.string() + ": " +
                             std::strerror(errno));
  const bool ok = write_all(fd, buf.data(), buf.size()) && ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  std::error_code ec;
  if (!ok) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot write checkpoint " + tmp.string() + ": " + std::strerror(err) +
                             " (the disk may be full; the earlier checkpoints are kept)");
  }
  std::filesystem::rename(tmp, file, ec);
  if (ec)
    throw std::runtime_error("cannot rename " + tmp.string() + " to " + file.string() + ": " +
                             ec.message());
  sync_folder(file.parent_path());
}

CheckpointReader::CheckpointReader(const std::filesystem::path& file) : path_(file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError("checkpoint " + file.string() + ": cannot read it");
  const std::string buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Cursor cur(buf, file);
  if (cur.take_bytes(8) != std::string(kMagic, 8))
    throw InputError("checkpoint " + file.string() +
                     " is not a sortflow checkpoint of this version");
  const auto n = cur.take<std::uint64_t>();
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto len = cur.take<std::uint32_t>();
    std::string name = cur.take_bytes(len);
    const auto size = cur.take<std::uint64_t>();
    const auto sum = cur.take<std::uint64_t>();
    std::string data = cur.take_bytes(size);
    if (fnv1a(data.data(), data.size()) != sum)
      throw InputError("checkpoint " + file.string() + ": section " + name +
                       " is corrupt (checksum)");
    sections_[std::move(name)] = std::move(data);
  }
  const std::size_t body = cur.position();
  if (cur.take<std::uint64_t>() != fnv1a(buf.data(), body) ||
      cur.take_bytes(8) != std::string(kEnd, 8) || cur.position() != buf.size())
    throw InputError("checkpoint " + file.string() + " is corrupt (file checksum)");
}

const std::string& CheckpointReader::bytes(const std::string& name) const {
  const auto it = sections_.find(name);
  if (it == sections_.end())
    throw InputError("checkpoint " + path_.string() + " has no section " + name +
                     " (written by another version of sortflow, or by another case kind)");
  return it->second;
}

const std::string& CheckpointReader::sized(const std::string& name, std::size_t size,
                                           bool exact) const {
  const std::string& b = bytes(name);
  if (exact ? b.size() != size : b.size() % size != 0)
    throw InputError("checkpoint " + path_.string() + ": section " + name + " has " +
                     std::to_string(b.size()) + " bytes, not " + (exact ? "" : "a multiple of ") +
                     std::to_string(size) + " (written by another build of sortflow)");
  return b;
}

void declare_checkpoint_keys(CaseSchema& s) {
  s.add("checkpoint.every_steps")
      .integer()
      .non_negative()
      .def_int(0)
      .doc("steps between two checkpoints in <output>/checkpoints (0: none); see docs/RESTART.md");
  s.add("checkpoint.every_wall_seconds")
      .real()
      .non_negative()
      .def(0.0)
      .unit("s")
      .doc(
          "wall time between two checkpoints (0: none); which steps it picks depends on the "
          "machine");
  s.add("checkpoint.keep").integer().min(1).def_int(2).doc("checkpoints kept (the oldest removed)");
}

CheckpointSettings checkpoint_settings(const Case& c) {
  CheckpointSettings s;
  s.every_steps = c.integer("checkpoint.every_steps");
  s.every_wall_seconds = c.real("checkpoint.every_wall_seconds");
  s.keep = static_cast<int>(c.integer("checkpoint.keep"));
  return s;
}

CheckpointSchedule::CheckpointSchedule(const Case& c, const std::filesystem::path& out_dir)
    : settings_(checkpoint_settings(c)), dir_(folder(out_dir)) {}

bool CheckpointSchedule::due(long step, bool last) {
  if (!settings_.enabled()) return false;
  if (last || (settings_.every_steps > 0 && step % settings_.every_steps == 0)) return true;
  if (settings_.every_wall_seconds <= 0) return false;
  const double since =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count();
  return mpi_any(since >= settings_.every_wall_seconds);
}

void CheckpointSchedule::write(const CheckpointWriter& w, long step) {
  last_ = std::chrono::steady_clock::now();
  if (mpi_rank() != 0) return;
  std::ostringstream name;
  name << "step_" << std::setw(9) << std::setfill('0') << step << ".ckpt";
  w.write(dir_ / name.str());
  auto all = checkpoints_in(dir_);
  std::error_code ec;
  for (std::size_t i = 0; i + settings_.keep < all.size(); ++i)
    std::filesystem::remove(all[i].second, ec);
}

std::filesystem::path newest_checkpoint(const std::filesystem::path& out_dir) {
  const auto all = checkpoints_in(CheckpointSchedule::folder(out_dir));
  return all.empty() ? std::filesystem::path() : all.back().second;
}

const std::vector<std::string>& restart_free_keys() {
  static const std::vector<std::string> keys{"time.end",   "output.interval", "output.log_every",
                                             "output.dir", "case.name",       "case.description",
                                             "checkpoint."};
  return keys;
}

void check_restart_case(const std::string& stored, const std::string& fresh,
                        const std::filesystem::path& ckpt,
                        const std::vector<std::string>& also_free) {
  const auto a = flatten(stored), b = flatten(fresh);
  std::vector<std::string> errors;
  for (const auto& [k, v] : a) {
    if (restart_may_change(k, also_free)) continue;
    const auto it = b.find(k);
    if (it == b.end())
      errors.push_back(k + " = " + v + " in checkpoint " + ckpt.string() +
                       " is missing from the case");
    else if (it->second != v)
      errors.push_back(
          k + " = " + it->second + " differs from the checkpoint's " + v + " (" + ckpt.string() +
          "): a restart may change only the end time and the output pacing, not the physics");
  }
  for (const auto& [k, v] : b)
    if (!restart_may_change(k, also_free) && !a.count(k))
      errors.push_back(k + " = " + v + " is not in checkpoint " + ckpt.string() + "'s case");
  if (!errors.empty()) throw InputError(errors);
}

}  // namespace sortflow
