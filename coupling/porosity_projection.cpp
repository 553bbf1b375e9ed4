#include "coupling/porosity_projection.h"

#include <algorithm>
#include <cmath>

namespace sortflow::coupling {

PorosityProjection::PorosityProjection(const Mesh& mesh, const PointLocator& locator, double floor,
                                       bool sphere_equivalent)
    : mesh_(mesh), locator_(locator), floor_(floor), sphere_equivalent_(sphere_equivalent) {}

void PorosityProjection::locate(const std::vector<Vec3>& x, const std::vector<Index>& ids) {
  loc_.resize(x.size());
  n_outside_ = 0;
  for (std::size_t p = 0; p < x.size(); ++p) {
    const Index id = ids.empty() ? static_cast<Index>(p) : ids[p];
    if (id >= static_cast<Index>(cell_of_id_.size())) cell_of_id_.resize(id + 1, -1);
    const Index start = cell_of_id_[id];
    loc_[p] = start >= 0 ? locator_.walk(start, x[p]) : locator_.locate(x[p]);
    cell_of_id_[id] = loc_[p].cell;
    if (!loc_[p].found()) ++n_outside_;
  }
}

template <class T>
std::vector<T> PorosityProjection::spread_impl(const std::vector<T>& a, const T& zero) const {
  std::vector<T> out(mesh_.n_nodes(), zero);
  const int nv = mesh_.dim() + 1;
  for (std::size_t p = 0; p < loc_.size(); ++p) {
    if (!loc_[p].found()) continue;
    const Index* cn = mesh_.cell(loc_[p].cell);
    for (int k = 0; k < nv; ++k) out[cn[k]] += a[p] * loc_[p].bary[k];
  }
  const auto& vol = mesh_.nodal_volume();
  for (std::size_t i = 0; i < out.size(); ++i) out[i] /= vol[i];
  return out;
}

std::vector<double> PorosityProjection::spread(const std::vector<double>& a) const { return spread_impl(a, 0.0); }

std::vector<Vec3> PorosityProjection::spread(const std::vector<Vec3>& a) const {
  return spread_impl(a, Vec3(Vec3::Zero()));
}

std::vector<double> PorosityProjection::porosity(const std::vector<double>& volumes) {
  std::vector<double> solid = spread(volumes);
  const auto& vol = mesh_.nodal_volume();
  solid_volume_ = 0.0;
  for (std::size_t i = 0; i < solid.size(); ++i) solid_volume_ += solid[i] * vol[i];
  n_clamped_ = 0;
  std::vector<double> phi(solid.size());
  const double c3 = 2.0 / std::sqrt(M_PI * std::sqrt(3.0));
  for (std::size_t i = 0; i < solid.size(); ++i) {
    double eps = solid[i];
    if (sphere_equivalent_) eps = c3 * std::pow(std::max(eps, 0.0), 1.5);
    double f = 1.0 - eps;
    if (f < floor_) {
      f = floor_;
      ++n_clamped_;
    }
    phi[i] = std::min(f, 1.0);
  }
  return phi;
}

}  // namespace sortflow::coupling
