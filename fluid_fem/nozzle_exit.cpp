#include "fluid_fem/nozzle_exit.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace sortflow::fluid {

namespace {

constexpr double pi = 3.14159265358979323846;

void require_positive(double v, const char* what) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string("nozzle_exit: ") + what + " must be > 0, got " +
                                std::to_string(v));
}

}  // namespace

double critical_pressure_ratio() {
  const double g = air_gamma;
  return std::pow((g + 1.0) / 2.0, g / (g - 1.0));
}

double air_viscosity(double temperature) {
  require_positive(temperature, "temperature");
  constexpr double mu_r = 1.716e-5, t_r = 273.15, s = 110.4;
  return mu_r * std::pow(temperature / t_r, 1.5) * (t_r + s) / (temperature + s);
}

NozzleExit nozzle_exit(const NozzleSupply& in) {
  require_positive(in.supply_pressure, "supply_pressure");
  require_positive(in.exit_diameter, "exit_diameter");
  require_positive(in.stagnation_temperature, "stagnation_temperature");
  require_positive(in.ambient_pressure, "ambient_pressure");
  require_positive(in.ambient_temperature, "ambient_temperature");
  const double g = air_gamma, R = air_gas_constant;
  const double p_a = in.ambient_pressure, t0 = in.stagnation_temperature;
  NozzleExit e;
  e.pressure_ratio = (p_a + in.supply_pressure) / p_a;
  e.choked = e.pressure_ratio >= critical_pressure_ratio();
  if (e.choked) {
    e.mach = 1.0;
    e.temperature = 2.0 * t0 / (g + 1.0);
    e.pressure = p_a * e.pressure_ratio / critical_pressure_ratio();
  } else {
    e.mach = std::sqrt(2.0 / (g - 1.0) * (std::pow(e.pressure_ratio, (g - 1.0) / g) - 1.0));
    e.temperature = t0 / (1.0 + 0.5 * (g - 1.0) * e.mach * e.mach);
    e.pressure = p_a;
  }
  e.density = e.pressure / (R * e.temperature);
  e.velocity = e.mach * std::sqrt(g * R * e.temperature);
  e.area = pi * in.exit_diameter * in.exit_diameter / 4.0;
  e.mass_flow = e.density * e.velocity * e.area;
  e.momentum_flux = e.density * e.velocity * e.velocity * e.area + (e.pressure - p_a) * e.area;
  e.ambient_density = p_a / (R * in.ambient_temperature);
  e.ambient_viscosity = air_viscosity(in.ambient_temperature);
  e.equivalent_velocity = e.momentum_flux / e.mass_flow;
  e.equivalent_area = e.mass_flow / (e.ambient_density * e.equivalent_velocity);
  e.equivalent_diameter = std::sqrt(4.0 * e.equivalent_area / pi);
  return e;
}

std::string describe(const NozzleExit& e) {
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "jet: p0/p_a = %.4f, %s exit: Mach %.4f, T_e = %.2f K, p_e = %.0f Pa, rho_e = %.4f "
                "kg/m^3, U_e = %.2f m/s\n"
                "jet: mass flow %.4e kg/s, momentum flux %.4e N (exit area %.4e m^2)\n"
                "jet: imposed (incompressible, ambient rho_a = %.4f kg/m^3, mu_a = %.4e Pa s): "
                "U_eq = %.2f m/s, d_eq = %.4f mm, Re = %.3g\n",
                e.pressure_ratio, e.choked ? "choked (notional nozzle)" : "subsonic", e.mach,
                e.temperature, e.pressure, e.density, e.velocity, e.mass_flow, e.momentum_flux,
                e.area, e.ambient_density, e.ambient_viscosity, e.equivalent_velocity,
                e.equivalent_diameter * 1e3, e.reynolds());
  return buf;
}

}  // namespace sortflow::fluid
