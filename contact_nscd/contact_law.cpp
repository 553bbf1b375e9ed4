#include "contact_nscd/contact_law.h"

#include <stdexcept>

namespace sortflow::nscd {

namespace {

double param(const LawParameters& p, const std::string& key, double def, double lo, double hi) {
  auto it = p.find(key);
  double v = it == p.end() ? def : it->second;
  if (!(v >= lo && v <= hi))
    throw std::invalid_argument(key + " must be in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], got " + std::to_string(v));
  return v;
}

void check_known(const LawParameters& p, const std::vector<std::string>& known,
                 const std::string& law) {
  for (const auto& [k, v] : p) {
    bool ok = false;
    for (const auto& n : known) ok = ok || n == k;
    if (!ok) throw std::invalid_argument("contact law '" + law + "' has no parameter '" + k + "'");
  }
}

const std::map<std::string, std::vector<std::string>>& law_params() {
  static const std::map<std::string, std::vector<std::string>> m = {
      {"frictionless", {"e"}},
      {"inelastic_coulomb", {"mu"}},
      {"restitution_coulomb", {"e", "mu"}},
      {"rolling_coulomb", {"e", "mu", "mu_r"}}};
  return m;
}

Registry<LawFactory> make_registry() {
  Registry<LawFactory> r("contact law");
  r.add("frictionless", [](const LawParameters& p) {
    check_known(p, law_params().at("frictionless"), "frictionless");
    return PairLaw{param(p, "e", 0.0, 0.0, 1.0), 0.0, 0.0};
  });
  r.add("inelastic_coulomb", [](const LawParameters& p) {
    check_known(p, law_params().at("inelastic_coulomb"), "inelastic_coulomb");
    return PairLaw{0.0, param(p, "mu", 0.5, 0.0, 2.0), 0.0};
  });
  r.add("restitution_coulomb", [](const LawParameters& p) {
    check_known(p, law_params().at("restitution_coulomb"), "restitution_coulomb");
    return PairLaw{param(p, "e", 0.5, 0.0, 1.0), param(p, "mu", 0.5, 0.0, 2.0), 0.0};
  });
  r.add("rolling_coulomb", [](const LawParameters& p) {
    check_known(p, law_params().at("rolling_coulomb"), "rolling_coulomb");
    return PairLaw{param(p, "e", 0.0, 0.0, 1.0), param(p, "mu", 0.5, 0.0, 2.0),
                   param(p, "mu_r", 0.0, 0.0, 1.0)};
  });
  return r;
}

}  // namespace

Registry<LawFactory>& contact_laws() {
  static Registry<LawFactory> r = make_registry();
  return r;
}

std::vector<std::string> contact_law_parameters(const std::string& law) {
  auto it = law_params().find(law);
  return it == law_params().end() ? std::vector<std::string>{} : it->second;
}

int ContactLawTable::add_material(const Material& m) {
  for (const auto& x : materials_)
    if (x.name == m.name) throw std::invalid_argument("material '" + m.name + "' defined twice");
  materials_.push_back(m);
  grow();
  return n_materials() - 1;
}

void ContactLawTable::grow() {
  int n = n_materials();
  std::vector<PairLaw> t(static_cast<std::size_t>(n) * n, default_);
  std::vector<char> s(static_cast<std::size_t>(n) * n, 0);
  for (int a = 0; a < n - 1; ++a)
    for (int b = 0; b < n - 1; ++b) {
      t[a * n + b] = table_[a * (n - 1) + b];
      s[a * n + b] = set_[a * (n - 1) + b];
    }
  table_ = std::move(t);
  set_ = std::move(s);
}

int ContactLawTable::index(const std::string& name) const {
  for (int i = 0; i < n_materials(); ++i)
    if (materials_[i].name == name) return i;
  std::string known;
  for (const auto& m : materials_) known += m.name + " ";
  throw std::out_of_range("unknown material '" + name + "'; known: " + known);
}

void ContactLawTable::set(const std::string& a, const std::string& b, const std::string& law,
                          const LawParameters& p) {
  set(index(a), index(b), contact_laws().get(law)(p));
}

void ContactLawTable::set_default(const PairLaw& law) {
  default_ = law;
  for (std::size_t k = 0; k < table_.size(); ++k)
    if (!set_[k]) table_[k] = law;
}

void ContactLawTable::set(int a, int b, const PairLaw& law) {
  int n = n_materials();
  table_[a * n + b] = table_[b * n + a] = law;
  set_[a * n + b] = set_[b * n + a] = 1;
}

}  // namespace sortflow::nscd
