#include "contact_nscd/grains.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sortflow::nscd {

double grain_mass(int dim, double r, double rho, bool mass_3d) {
  if (dim == 3 || mass_3d) return rho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  return rho * std::numbers::pi * r * r;
}

double grain_inertia(int dim, double r, double m) {
  return dim == 3 ? 0.4 * m * r * r : 0.5 * m * r * r;
}

Index Grains::add(const Vec3& pos, double r, double rho, int mat, const Vec3& vel,
                  const Vec3& omega, bool mass_3d) {
  double m = grain_mass(dim_, r, rho, mass_3d);
  return add_with_mass(pos, r, m, grain_inertia(dim_, r, m), mat, vel, omega);
}

Index Grains::add_with_mass(const Vec3& pos, double r, double m, double inertia, int mat,
                            const Vec3& vel, const Vec3& omega) {
  ++revision_;
  Index new_id = static_cast<Index>(index_of_id_.size());
  index_of_id_.push_back(size());
  x.push_back(pos);
  v.push_back(vel);
  w.push_back(dim_ == 2 ? Vec3(0, 0, omega.z()) : omega);
  q.push_back(Eigen::Quaterniond::Identity());
  radius.push_back(r);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / inertia);
  material.push_back(mat);
  id.push_back(new_id);
  force.push_back(Vec3::Zero());
  torque.push_back(Vec3::Zero());
  shape.push_back(-1);
  inv_inertia_body.push_back(Vec3::Constant(1.0 / inertia));
  return new_id;
}

void Grains::remove(Index i) {
  ++revision_;
  Index last = size() - 1;
  if (shape[i] >= 0) --n_clusters_;
  index_of_id_[id[i]] = -1;
  if (i != last) {
    for_each_array([&](auto& a) { a[i] = a[last]; });
    index_of_id_[id[i]] = i;
  }
  for_each_array([](auto& a) { a.pop_back(); });
}

namespace {
template <class T>
void apply(std::vector<T>& a, const std::vector<Index>& perm, std::vector<T>& tmp) {
  tmp.resize(a.size());
  for (std::size_t k = 0; k < perm.size(); ++k) tmp[k] = a[perm[k]];
  a.swap(tmp);
}
}  // namespace

void Grains::permute(const std::vector<Index>& perm) {
  // The detection permutes at every rebuild; in a sparse stream the cell order rarely changes
  // between two rebuilds: the identity moves nothing and allocates nothing.
  bool identity = true;
  for (std::size_t k = 0; k < perm.size() && identity; ++k)
    identity = perm[k] == static_cast<Index>(k);
  if (identity) return;
  {
    std::vector<Vec3> t;
    apply(x, perm, t);
    apply(v, perm, t);
    apply(w, perm, t);
    apply(force, perm, t);
    apply(torque, perm, t);
    apply(inv_inertia_body, perm, t);
  }
  {
    std::vector<Eigen::Quaterniond> t;
    apply(q, perm, t);
  }
  {
    std::vector<double> t;
    apply(radius, perm, t);
    apply(mass, perm, t);
    apply(inv_mass, perm, t);
    apply(inv_inertia, perm, t);
  }
  {
    std::vector<int> t;
    apply(material, perm, t);
    apply(shape, perm, t);
  }
  {
    std::vector<Index> t;
    apply(id, perm, t);
  }
  for (Index i = 0; i < size(); ++i) index_of_id_[id[i]] = i;
}

void Grains::make_last_cluster(int k, const Vec3& inv_moments,
                               const Eigen::Quaterniond& orientation) {
  shape.back() = k;
  inv_inertia_body.back() = inv_moments;
  q.back() = orientation.normalized();
  ++n_clusters_;
}

void Grains::clear_forces() {
  std::fill(force.begin(), force.end(), Vec3::Zero());
  std::fill(torque.begin(), torque.end(), Vec3::Zero());
}

double Grains::min_radius() const {
  return radius.empty() ? 0.0 : *std::min_element(radius.begin(), radius.end());
}
double Grains::max_radius() const {
  return radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end());
}
std::pair<Vec3, Vec3> Grains::bounding_box() const {
  Vec3 lo = x[0], hi = x[0];
  for (Index i = 1; i < size(); ++i) {
    lo = lo.cwiseMin(x[i]);
    hi = hi.cwiseMax(x[i]);
  }
  return {lo, hi};
}
double Grains::total_mass() const {
  double s = 0;
  for (double m : mass) s += m;
  return s;
}
double Grains::kinetic_energy() const {
  double e = 0;
  for (Index i = 0; i < size(); ++i) {
    if (shape[i] < 0) {
      e += 0.5 * mass[i] * v[i].squaredNorm() + 0.5 * w[i].squaredNorm() / inv_inertia[i];
    } else {
      const Vec3 wb = q[i].conjugate() * w[i];  // body-frame angular velocity
      e += 0.5 * mass[i] * v[i].squaredNorm() +
           0.5 * wb.cwiseProduct(wb).cwiseQuotient(inv_inertia_body[i]).sum();
    }
  }
  return e;
}

}  // namespace sortflow::nscd
