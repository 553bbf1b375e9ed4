// A time series given as a table: value(t) by linear interpolation between (t_i, v_i) rows,
// constant beyond the ends, or periodic with the given period (t taken modulo period).
// Used for measured inflow laws (the jig pump), `boundary.<g>.normal_velocity_table`.
//
// File format: text, one "t, value" pair per line (comma, semicolon or blanks), lines starting
// with '#' and a non-numeric header line are skipped; t strictly increasing.
#pragma once

#include <string>
#include <vector>

namespace sortflow::fluid {

class TimeTable {
 public:
  TimeTable() = default;
  TimeTable(std::vector<double> t, std::vector<double> v, double period = 0.0);
  /// Read a two-column file; throws InputError naming `key` on a bad file.
  static TimeTable load(const std::string& path, const std::string& key, double period = 0.0);
  double operator()(double t) const;
  bool empty() const { return t_.empty(); }
  std::size_t size() const { return t_.size(); }

 private:
  std::vector<double> t_, v_;
  double period_ = 0.0;
};

}  // namespace sortflow::fluid
