#include "coupling/drag_law.h"

#include <algorithm>
#include <cmath>

namespace sortflow::coupling {

namespace {

constexpr double re_floor = 1e-12;  // Re → 0: the laws stay finite through γ, not C_D

class Dallavalle : public DragLaw {
 public:
  explicit Dallavalle(const DragParameters& p) : p_(p) {}
  double gamma(const DragInput& in) const override {
    const double area = M_PI * in.diameter * in.diameter / 4.0;
    const double s = 0.63 * std::sqrt(in.slip) + 4.8 * std::sqrt(in.viscosity / (in.density * in.diameter * in.porosity));
    return p_.multiplier * std::pow(in.porosity, -p_.beta) * area * 0.5 * in.density * s * s;
  }
  std::string name() const override { return "dallavalle"; }

 private:
  DragParameters p_;
};

/// ½ ρ A C_D |w| written without dividing by |w| (finite at |w| = 0):
/// C_D |w| = (0.63 √|w| + 4.8 √(μ/(φ ρ d)))².
double dallavalle_cd_times_slip(const DragInput& in) {
  const double s = 0.63 * std::sqrt(in.slip) + 4.8 * std::sqrt(in.viscosity / (in.density * in.diameter * in.porosity));
  return s * s;
}

class DiFelice : public DragLaw {
 public:
  explicit DiFelice(const DragParameters& p) : p_(p) {}
  double gamma(const DragInput& in) const override {
    const double area = M_PI * in.diameter * in.diameter / 4.0;
    const double re = std::max(particle_reynolds(in), re_floor);
    return p_.multiplier * 0.5 * in.density * area * dallavalle_cd_times_slip(in) *
           std::pow(in.porosity, 1.0 - difelice_chi(re));
  }
  std::string name() const override { return "difelice"; }

 private:
  DragParameters p_;
};

class HolzerSommerfeld : public DragLaw {
 public:
  explicit HolzerSommerfeld(const DragParameters& p) : p_(p) {}
  double gamma(const DragInput& in) const override {
    const double area = M_PI * in.diameter * in.diameter / (4.0 * in.crosswise_sphericity);
    const double re = std::max(particle_reynolds(in), re_floor);
    // C_D |w| with Re = φ ρ d |w| / μ, i.e. |w| = Re μ / (φ ρ d).
    const double slip = re * in.viscosity / (in.porosity * in.density * in.diameter);
    const double cd_w = holzer_sommerfeld_cd(re, in.sphericity, in.crosswise_sphericity) * slip;
    return p_.multiplier * 0.5 * in.density * area * cd_w * std::pow(in.porosity, 1.0 - difelice_chi(re));
  }
  std::string name() const override { return "holzer_sommerfeld"; }

 private:
  DragParameters p_;
};

}  // namespace

double particle_reynolds(const DragInput& in) { return in.porosity * in.density * in.diameter * in.slip / in.viscosity; }

double difelice_chi(double re) {
  const double l = 1.5 - std::log10(std::max(re, re_floor));
  return 3.7 - 0.65 * std::exp(-0.5 * l * l);
}

double holzer_sommerfeld_cd(double re, double phs, double phc) {
  re = std::max(re, re_floor);
  return 8.0 / (re * std::sqrt(phc)) + 16.0 / (re * std::sqrt(phs)) + 3.0 / (std::sqrt(re) * std::pow(phs, 0.75)) +
         0.42 * std::pow(10.0, 0.4 * std::pow(-std::log10(phs), 0.2)) / phc;
}

Registry<DragFactory>& drag_laws() {
  static Registry<DragFactory> r = [] {
    Registry<DragFactory> reg("drag law");
    reg.add("dallavalle", [](const DragParameters& p) { return std::make_unique<Dallavalle>(p); });
    reg.add("difelice", [](const DragParameters& p) { return std::make_unique<DiFelice>(p); });
    reg.add("holzer_sommerfeld", [](const DragParameters& p) { return std::make_unique<HolzerSommerfeld>(p); });
    return reg;
  }();
  return r;
}

}  // namespace sortflow::coupling
