#include "cases/belt_sorter/prediction.h"

namespace sortflow::belt_sorter {

namespace {

Arrival line_scan(const PredictionSetup& s, const Detection& d) {
  if (!(s.belt_speed > 0)) return {};
  return {true, d.t + (s.x_bar - s.x_detection) / s.belt_speed, d.x.y(), s.belt_speed};
}

class LineScan : public PredictionModel {
 public:
  explicit LineScan(const PredictionSetup& s) : s_(s) {}
  Arrival predict(const Detection& d) const override { return line_scan(s_, d); }

 private:
  PredictionSetup s_;
};

class AreaScan : public PredictionModel {
 public:
  explicit AreaScan(const PredictionSetup& s) : s_(s) {}
  Arrival predict(const Detection& d) const override {
    if (!(d.vx_measured > 0)) return line_scan(s_, d);
    const double flight = (s_.x_bar - s_.x_detection) / d.vx_measured;
    return {true, d.t + flight, d.x.y() + d.vy_measured * flight, d.vx_measured};
  }

 private:
  PredictionSetup s_;
};

class Ideal : public PredictionModel {
 public:
  Arrival predict(const Detection& d) const override {
    if (!d.arrived || !(d.vx_true > 0)) return {};
    return {true, d.t_true, d.y_true, d.vx_true};
  }
};

}  // namespace

Registry<PredictionFactory>& prediction_models() {
  static Registry<PredictionFactory> r = [] {
    Registry<PredictionFactory> reg("prediction model");
    reg.add("line_scan", [](const PredictionSetup& s) { return std::make_unique<LineScan>(s); });
    reg.add("area_scan", [](const PredictionSetup& s) { return std::make_unique<AreaScan>(s); });
    reg.add("ideal", [](const PredictionSetup&) { return std::make_unique<Ideal>(); });
    return reg;
  }();
  return r;
}

}  // namespace sortflow::belt_sorter
