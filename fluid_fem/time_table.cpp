#include "fluid_fem/time_table.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/input_error.h"

namespace sortflow::fluid {

TimeTable::TimeTable(std::vector<double> t, std::vector<double> v, double period)
    : t_(std::move(t)), v_(std::move(v)), period_(period) {
  if (t_.size() != v_.size() || t_.empty())
    throw std::invalid_argument("TimeTable: need as many times as values, at least one");
  for (std::size_t i = 1; i < t_.size(); ++i)
    if (!(t_[i] > t_[i - 1])) throw std::invalid_argument("TimeTable: times must increase");
}

TimeTable TimeTable::load(const std::string& path, const std::string& key, double period) {
  std::ifstream in(path);
  if (!in) throw InputError(key + ": cannot read time table '" + path + "'");
  std::vector<double> t, v;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::replace(line.begin(), line.end(), ';', ' ');
    std::istringstream ls(line);
    double a, b;
    if (!(ls >> a >> b)) {
      if (t.empty()) continue;  // header
      throw InputError(key + ": bad line " + std::to_string(n) + " in time table '" + path + "'");
    }
    if (!t.empty() && !(a > t.back()))
      throw InputError(key + ": times must increase (line " + std::to_string(n) + " of '" + path +
                       "')");
    t.push_back(a);
    v.push_back(b);
  }
  if (t.empty()) throw InputError(key + ": time table '" + path + "' has no rows");
  return TimeTable(std::move(t), std::move(v), period);
}

double TimeTable::operator()(double t) const {
  if (period_ > 0.0)
    t = t_.front() + std::fmod(std::fmod(t - t_.front(), period_) + period_, period_);
  if (t <= t_.front()) return v_.front();
  if (t >= t_.back()) return v_.back();
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  const std::size_t i = static_cast<std::size_t>(it - t_.begin());
  const double s = (t - t_[i - 1]) / (t_[i] - t_[i - 1]);
  return (1 - s) * v_[i - 1] + s * v_[i];
}

}  // namespace sortflow::fluid
