// Materials and contact laws per material pair (docs/MODEL.md §2.1).
//
// A Material is a name and a density. Obstacles carry a material too (a "wall", a "belt"),
// so every contact has a pair (m_a, m_b) and the ContactLawTable gives its law, symmetric in
// the pair. A law is chosen by name from the case file through `contact_laws()` (a Registry);
// every registered law reduces to the parameters of one local problem, PairLaw:
//
//   normal:   P_n >= 0,  U_n+ >= u*,  P_n (U_n+ - u*) = 0, with
//             u* = -g/h                                  (inelastic: no overlap at step end)
//             u* = max(-g/h, -e U_n-)  if the contact closes within the step (g + h U_n^f <= 0)
//                                                        (Newton restitution e)
//   friction: |P_t| <= mu P_n, P_t = -mu P_n U_t/|U_t| when sliding (Coulomb, U_t includes the
//             rotation of both bodies at the contact point);
//   rolling:  |M_r| <= mu_r R* P_n opposing the relative rolling velocity (w_a - w_b)_t,
//             R* = r_a r_b / (r_a + r_b) (r_a against an obstacle).
//
// Registered laws (name: parameters read; unit, default, valid range):
//   "frictionless"          : e (-, 0, [0,1])
//   "inelastic_coulomb"     : mu (-, 0.5, [0,2])                          (the jig)
//   "restitution_coulomb"   : e (-, 0.5, [0,1]), mu (-, 0.5, [0,2])
//   "rolling_coulomb"       : e (-, 0, [0,1]), mu (-, 0.5, [0,2]), mu_r (-, 0, [0,1]) (sorter)
// Reference: M. Jean, CMAME 177 (1999); J.J. Moreau, Eur. J. Mech. A 13 (1994).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/registry.h"

namespace sortflow::nscd {

struct Material {
  std::string name;
  double density = 2500.0;  ///< kg/m^3 (> 0); obstacles' density is unused
};

/// Parameters of the local problem of one material pair.
struct PairLaw {
  double e = 0.0;     ///< Newton normal restitution, [0, 1]
  double mu = 0.5;    ///< Coulomb sliding friction, [0, 2]
  double mu_r = 0.0;  ///< rolling resistance (dimensionless, times R* P_n), [0, 1]
};

/// Named parameters given for a pair (from the case file or code); a law reads what it needs.
using LawParameters = std::map<std::string, double>;
/// Builds a PairLaw from parameters; throws std::invalid_argument naming a bad parameter.
using LawFactory = std::function<PairLaw(const LawParameters&)>;

/// The registry of contact laws (populated with the built-in laws on first use).
Registry<LawFactory>& contact_laws();
/// The parameter names a law reads (for the case schema and messages).
std::vector<std::string> contact_law_parameters(const std::string& law);

/// Materials by name plus a symmetric table of pair laws.
class ContactLawTable {
 public:
  /// Add a material; returns its index. Throws on a duplicate name.
  int add_material(const Material& m);
  int n_materials() const { return static_cast<int>(materials_.size()); }
  const Material& material(int i) const { return materials_[i]; }
  /// Index of a material by name; throws std::out_of_range naming the known materials.
  int index(const std::string& name) const;
  /// Set the law of the pair (a, b) (and (b, a)) by law name and parameters.
  void set(const std::string& a, const std::string& b, const std::string& law,
           const LawParameters& p);
  void set(int a, int b, const PairLaw& law);
  /// Use this law for every pair not set explicitly.
  void set_default(const PairLaw& law);
  const PairLaw& law(int a, int b) const { return table_[a * n_materials() + b]; }

 private:
  void grow();
  std::vector<Material> materials_;
  std::vector<PairLaw> table_;
  std::vector<char> set_;
  PairLaw default_;
};

}  // namespace sortflow::nscd
