#include "core/mesh.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <stdexcept>
#include <unordered_map>

namespace sortflow {

namespace {

struct FacetKey {
  std::array<Index, 3> n{-1, -1, -1};
  bool operator==(const FacetKey& o) const { return n == o.n; }
};
struct FacetKeyHash {
  std::size_t operator()(const FacetKey& k) const {
    std::size_t h = static_cast<std::size_t>(k.n[0]) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::size_t>(k.n[1]) + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    h ^= static_cast<std::size_t>(k.n[2]) + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    return h;
  }
};
FacetKey make_key(const Index* nodes, int n) {
  FacetKey k;
  for (int i = 0; i < n; ++i) k.n[i] = nodes[i];
  auto order = [&](int a, int b) {
    if (k.n[a] > k.n[b]) std::swap(k.n[a], k.n[b]);
  };
  order(0, 1);
  if (n == 3) {
    order(1, 2);
    order(0, 1);
  }
  return k;
}

double signed_measure(int dim, const std::vector<Vec3>& x, const Index* c) {
  if (dim == 2) {
    Vec3 a = x[c[1]] - x[c[0]], b = x[c[2]] - x[c[0]];
    return 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  Vec3 a = x[c[1]] - x[c[0]], b = x[c[2]] - x[c[0]], d = x[c[3]] - x[c[0]];
  return a.dot(b.cross(d)) / 6.0;
}

}  // namespace

Mesh::Mesh(int dim, std::vector<Vec3> nodes, std::vector<Index> cells,
           const std::map<std::string, std::vector<Index>>& boundary_facets,
           std::vector<std::string> domain_groups)
    : dim_(dim), nodes_(std::move(nodes)), cells_(std::move(cells)),
      domain_groups_(std::move(domain_groups)) {
  if (dim != 2 && dim != 3) throw std::invalid_argument("Mesh: dim must be 2 or 3");
  const int nv = dim + 1;
  // Orient cells positively.
  for (std::size_t c = 0; c < n_cells(); ++c) {
    Index* cn = &cells_[c * nv];
    if (signed_measure(dim, nodes_, cn) < 0) std::swap(cn[0], cn[1]);
  }
  // Match boundary facets to cells.
  std::unordered_map<FacetKey, std::pair<std::string, std::size_t>, FacetKeyHash> wanted;
  for (const auto& [name, f] : boundary_facets) {
    BoundaryGroup g;
    g.name = name;
    g.tag = static_cast<int>(boundaries_.size()) + 1;
    g.facet_nodes = f;
    std::size_t nf = f.size() / dim;
    g.facet_cell.assign(nf, -1);
    g.facet_normal.assign(nf, Vec3::Zero());
    g.facet_measure.assign(nf, 0.0);
    boundaries_.push_back(std::move(g));
  }
  std::vector<std::unordered_map<FacetKey, std::size_t, FacetKeyHash>> maps(boundaries_.size());
  for (std::size_t b = 0; b < boundaries_.size(); ++b)
    for (std::size_t i = 0; i < boundaries_[b].n_facets(); ++i)
      maps[b][make_key(&boundaries_[b].facet_nodes[i * dim], dim)] = i;
  if (!boundaries_.empty()) {
    for (std::size_t c = 0; c < n_cells(); ++c) {
      const Index* cn = &cells_[c * nv];
      for (int skip = 0; skip < nv; ++skip) {
        Index f[3];
        int k = 0;
        for (int j = 0; j < nv; ++j)
          if (j != skip) f[k++] = cn[j];
        FacetKey key = make_key(f, dim);
        for (std::size_t b = 0; b < boundaries_.size(); ++b) {
          auto it = maps[b].find(key);
          if (it == maps[b].end()) continue;
          auto& g = boundaries_[b];
          std::size_t i = it->second;
          g.facet_cell[i] = static_cast<Index>(c);
          // Reorder facet nodes so that the normal from their orientation points outward.
          Index* fn = &g.facet_nodes[i * dim];
          const Vec3& opp = nodes_[cn[skip]];
          Vec3 nrm, centre;
          if (dim == 2) {
            Vec3 t = nodes_[fn[1]] - nodes_[fn[0]];
            nrm = Vec3(t.y(), -t.x(), 0.0);
            g.facet_measure[i] = t.norm();
            centre = 0.5 * (nodes_[fn[0]] + nodes_[fn[1]]);
          } else {
            nrm = 0.5 * (nodes_[fn[1]] - nodes_[fn[0]]).cross(nodes_[fn[2]] - nodes_[fn[0]]);
            g.facet_measure[i] = nrm.norm();
            centre = (nodes_[fn[0]] + nodes_[fn[1]] + nodes_[fn[2]]) / 3.0;
          }
          if (nrm.dot(centre - opp) < 0) {
            std::swap(fn[0], fn[1]);
            nrm = -nrm;
          }
          g.facet_normal[i] = nrm.normalized();
        }
      }
    }
    for (const auto& g : boundaries_)
      for (Index fc : g.facet_cell)
        if (fc < 0)
          throw std::runtime_error("boundary group '" + g.name +
                                   "' has a facet that bounds no cell of the domain");
  }
  compute_geometry();
  build_adjacency();
}

void Mesh::compute_geometry() {
  const int nv = dim_ + 1;
  std::size_t nc = n_cells();
  volume_.resize(nc);
  diameter_.resize(nc);
  nodal_volume_.assign(n_nodes(), 0.0);
  for (std::size_t c = 0; c < nc; ++c) {
    const Index* cn = &cells_[c * nv];
    volume_[c] = signed_measure(dim_, nodes_, cn);
    double h = 0;
    for (int i = 0; i < nv; ++i)
      for (int j = i + 1; j < nv; ++j) h = std::max(h, (nodes_[cn[i]] - nodes_[cn[j]]).norm());
    diameter_[c] = h;
    for (int i = 0; i < nv; ++i) nodal_volume_[cn[i]] += volume_[c] / nv;
  }
  if (!nodes_.empty()) {
    lo_ = hi_ = nodes_[0];
    for (const auto& x : nodes_) {
      lo_ = lo_.cwiseMin(x);
      hi_ = hi_.cwiseMax(x);
    }
  }
}

void Mesh::build_adjacency() {
  const int nv = dim_ + 1;
  std::vector<std::vector<Index>> nb(n_nodes());
  for (std::size_t c = 0; c < n_cells(); ++c) {
    const Index* cn = &cells_[c * nv];
    for (int i = 0; i < nv; ++i)
      for (int j = 0; j < nv; ++j) nb[cn[i]].push_back(cn[j]);
  }
  adj_offsets_.assign(n_nodes() + 1, 0);
  adj_.clear();
  for (std::size_t i = 0; i < n_nodes(); ++i) {
    auto& v = nb[i];
    v.push_back(static_cast<Index>(i));
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    adj_.insert(adj_.end(), v.begin(), v.end());
    adj_offsets_[i + 1] = static_cast<Index>(adj_.size());
  }
}

Index Mesh::bandwidth() const {
  Index bw = 0;
  for (std::size_t i = 0; i < n_nodes(); ++i)
    for (Index k = adj_offsets_[i]; k < adj_offsets_[i + 1]; ++k)
      bw = std::max<Index>(bw, std::abs(adj_[k] - static_cast<Index>(i)));
  return bw;
}

Index Mesh::renumber() {
  const std::size_t n = n_nodes();
  const int nv = dim_ + 1;
  auto degree = [&](Index i) { return adj_offsets_[i + 1] - adj_offsets_[i]; };
  std::vector<Index> order;
  order.reserve(n);
  std::vector<char> seen(n, 0);
  std::vector<Index> level(n, -1);
  auto bfs_farthest = [&](Index s) {
    std::fill(level.begin(), level.end(), -1);
    std::queue<Index> q;
    q.push(s);
    level[s] = 0;
    Index last = s;
    while (!q.empty()) {
      Index v = q.front();
      q.pop();
      last = v;
      for (Index k = adj_offsets_[v]; k < adj_offsets_[v + 1]; ++k)
        if (level[adj_[k]] < 0) {
          level[adj_[k]] = level[v] + 1;
          q.push(adj_[k]);
        }
    }
    return last;
  };
  std::vector<Index> nbrs;
  for (std::size_t start = 0; start < n; ++start) {
    if (seen[start]) continue;
    // A pseudo-peripheral start node: two BFS sweeps from the component.
    Index s = bfs_farthest(bfs_farthest(static_cast<Index>(start)));
    std::queue<Index> q;
    q.push(s);
    seen[s] = 1;
    while (!q.empty()) {
      Index v = q.front();
      q.pop();
      order.push_back(v);
      nbrs.clear();
      for (Index k = adj_offsets_[v]; k < adj_offsets_[v + 1]; ++k)
        if (!seen[adj_[k]]) nbrs.push_back(adj_[k]);
      std::sort(nbrs.begin(), nbrs.end(), [&](Index a, Index b) { return degree(a) < degree(b); });
      for (Index u : nbrs) {
        seen[u] = 1;
        q.push(u);
      }
    }
  }
  std::reverse(order.begin(), order.end());
  std::vector<Index> new_of(n);
  for (std::size_t i = 0; i < n; ++i) new_of[order[i]] = static_cast<Index>(i);
  std::vector<Vec3> x(n);
  for (std::size_t i = 0; i < n; ++i) x[new_of[i]] = nodes_[i];
  nodes_ = std::move(x);
  for (auto& c : cells_) c = new_of[c];
  for (auto& g : boundaries_)
    for (auto& f : g.facet_nodes) f = new_of[f];
  // Sort cells by their lowest node.
  std::size_t nc = n_cells();
  std::vector<Index> corder(nc);
  std::iota(corder.begin(), corder.end(), 0);
  std::vector<Index> key(nc);
  for (std::size_t c = 0; c < nc; ++c)
    key[c] = *std::min_element(&cells_[c * nv], &cells_[c * nv] + nv);
  std::stable_sort(corder.begin(), corder.end(), [&](Index a, Index b) { return key[a] < key[b]; });
  std::vector<Index> cells(cells_.size()), new_cell(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    new_cell[corder[c]] = static_cast<Index>(c);
    std::copy(&cells_[corder[c] * nv], &cells_[corder[c] * nv] + nv, &cells[c * nv]);
  }
  cells_ = std::move(cells);
  for (auto& g : boundaries_)
    for (auto& fc : g.facet_cell) fc = new_cell[fc];
  compute_geometry();
  build_adjacency();
  return bandwidth();
}

const BoundaryGroup* Mesh::boundary(const std::string& name) const {
  for (const auto& g : boundaries_)
    if (g.name == name) return &g;
  return nullptr;
}

std::vector<std::string> Mesh::boundary_names() const {
  std::vector<std::string> out;
  for (const auto& g : boundaries_) out.push_back(g.name);
  return out;
}

Mesh make_box_mesh(int dim, std::array<int, 3> n, Vec3 L) {
  const int nx = n[0], ny = n[1], nz = dim == 3 ? n[2] : 0;
  auto id = [&](int i, int j, int k) { return static_cast<Index>(i + (nx + 1) * (j + (ny + 1) * k)); };
  std::vector<Vec3> x;
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i)
        x.emplace_back(L.x() * i / nx, L.y() * j / ny, dim == 3 ? L.z() * k / nz : 0.0);
  std::vector<Index> cells;
  std::map<std::string, std::vector<Index>> bnd;
  if (dim == 2) {
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        Index a = id(i, j, 0), b = id(i + 1, j, 0), c = id(i + 1, j + 1, 0), d = id(i, j + 1, 0);
        if ((i + j) % 2 == 0)
          cells.insert(cells.end(), {a, b, c, a, c, d});
        else
          cells.insert(cells.end(), {a, b, d, b, c, d});
      }
    for (int i = 0; i < nx; ++i) {
      bnd["bottom"].insert(bnd["bottom"].end(), {id(i, 0, 0), id(i + 1, 0, 0)});
      bnd["top"].insert(bnd["top"].end(), {id(i, ny, 0), id(i + 1, ny, 0)});
    }
    for (int j = 0; j < ny; ++j) {
      bnd["left"].insert(bnd["left"].end(), {id(0, j, 0), id(0, j + 1, 0)});
      bnd["right"].insert(bnd["right"].end(), {id(nx, j, 0), id(nx, j + 1, 0)});
    }
  } else {
    const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          for (const auto& p : perms) {
            int v[3] = {i, j, k};
            cells.push_back(id(v[0], v[1], v[2]));
            for (int s = 0; s < 3; ++s) {
              v[p[s]] += 1;
              cells.push_back(id(v[0], v[1], v[2]));
            }
          }
    // Boundary quads split along the diagonal from their lowest to their highest corner,
    // which is how the Kuhn tetrahedra cut them.
    auto quad = [&](const std::string& name, Index a, Index b, Index c, Index d) {
      auto& f = bnd[name];
      f.insert(f.end(), {a, b, c, a, c, d});
    };
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j) {
        quad("left", id(0, j, k), id(0, j + 1, k), id(0, j + 1, k + 1), id(0, j, k + 1));
        quad("right", id(nx, j, k), id(nx, j + 1, k), id(nx, j + 1, k + 1), id(nx, j, k + 1));
      }
    for (int k = 0; k < nz; ++k)
      for (int i = 0; i < nx; ++i) {
        quad("bottom", id(i, 0, k), id(i + 1, 0, k), id(i + 1, 0, k + 1), id(i, 0, k + 1));
        quad("top", id(i, ny, k), id(i + 1, ny, k), id(i + 1, ny, k + 1), id(i, ny, k + 1));
      }
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        quad("front", id(i, j, 0), id(i + 1, j, 0), id(i + 1, j + 1, 0), id(i, j + 1, 0));
        quad("back", id(i, j, nz), id(i + 1, j, nz), id(i + 1, j + 1, nz), id(i, j + 1, nz));
      }
  }
  Mesh m(dim, std::move(x), std::move(cells), bnd, {"domain"});
  m.renumber();
  return m;
}

}  // namespace sortflow
