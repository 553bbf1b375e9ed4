#include "contact_nscd/obstacles.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <stdexcept>

namespace sortflow::nscd {

int Obstacles::add_group(const std::string& name, int material,
                         std::unique_ptr<KinematicDriver> driver) {
  if (group_index(name) >= 0) throw std::invalid_argument("obstacle group '" + name + "' twice");
  groups_.push_back(ObstacleGroup{name, material, std::move(driver)});
  return n_groups() - 1;
}

int Obstacles::group_index(const std::string& name) const {
  for (int g = 0; g < n_groups(); ++g)
    if (groups_[g].name == name) return g;
  return -1;
}

void Obstacles::add_plane(const Vec3& point, const Vec3& normal, int group) {
  Vec3 n = normal.normalized();
  planes_.push_back(Plane{point, n, point, group});
}

void Obstacles::add_box_container(const Vec3& lo, const Vec3& hi,
                                  const std::vector<std::string>& faces, int group) {
  for (const auto& f : faces) {
    if (f.size() != 2 || (f[0] != '-' && f[0] != '+') || f[1] < 'x' || f[1] > 'z' ||
        (dim_ == 2 && f[1] == 'z'))
      throw std::invalid_argument("box face '" + f + "' is not one of -x +x -y +y" +
                                  (dim_ == 3 ? " -z +z" : ""));
    int axis = f[1] - 'x';
    Vec3 n = Vec3::Zero();
    n[axis] = f[0] == '-' ? 1.0 : -1.0;
    add_plane(f[0] == '-' ? lo : hi, n, group);
  }
}

Index Obstacles::vertex_for(const void* mesh, Index node, const Vec3& pos, int group) {
  if (mesh)
    for (std::size_t k = 0; k < vertex_source_.size(); ++k)
      if (vertex_source_[k].first == mesh && vertex_source_[k].second == node &&
          vertex_group_[k] == group)
        return static_cast<Index>(k);
  vertex0_.push_back(pos);
  vertex_.push_back(pos);
  vertex_group_.push_back(group);
  vertex_source_.emplace_back(mesh, mesh ? node : -1);
  return static_cast<Index>(vertex_.size() - 1);
}

void Obstacles::add_boundary(const Mesh& mesh, const BoundaryGroup& bg, int group) {
  if (mesh.dim() != dim_)
    throw std::invalid_argument("mesh dimension differs from the grains' dimension");
  add_facets(mesh.nodes(), bg, group, &mesh);
}

void Obstacles::add_facets(const std::vector<Vec3>& nodes, const BoundaryGroup& bg, int group,
                           const void* source) {
  const int d = dim_;
  // Node -> vertex map for this group (linear search in vertex_for is O(n^2): use a map).
  std::map<Index, Index> local;
  for (std::size_t f = 0; f < bg.n_facets(); ++f) {
    std::array<Index, 3> v{};
    for (int k = 0; k < d; ++k) {
      Index node = bg.facet_nodes[f * d + k];
      auto it = local.find(node);
      if (it == local.end()) {
        vertex0_.push_back(nodes[node]);
        vertex_.push_back(nodes[node]);
        vertex_group_.push_back(group);
        vertex_source_.emplace_back(source, node);
        it = local.emplace(node, static_cast<Index>(vertex_.size() - 1)).first;
      }
      v[k] = it->second;
    }
    Vec3 n_in = -bg.facet_normal[f];
    if (d == 3) {
      Triangle t;
      t.v = v;
      t.n_in = n_in;
      t.group = group;
      triangles_.push_back(t);
    } else {
      Segment s;
      s.v = {v[0], v[1]};
      s.n_in = n_in;
      s.group = group;
      segments_.push_back(s);
    }
  }
  finalized_ = false;
}

void Obstacles::add_triangle(const Vec3& a, const Vec3& b, const Vec3& c, int group, bool flip) {
  Triangle t;
  t.v = {vertex_for(nullptr, -1, a, group), vertex_for(nullptr, -1, b, group),
         vertex_for(nullptr, -1, c, group)};
  t.n_in = (b - a).cross(c - a).normalized() * (flip ? -1.0 : 1.0);
  t.group = group;
  triangles_.push_back(t);
  finalized_ = false;
}

void Obstacles::add_segment(const Vec3& a, const Vec3& b, int group, bool flip) {
  Segment s;
  s.v = {vertex_for(nullptr, -1, a, group), vertex_for(nullptr, -1, b, group)};
  Vec3 t = (b - a).normalized();
  s.n_in = Vec3(-t.y(), t.x(), 0.0) * (flip ? -1.0 : 1.0);
  s.group = group;
  segments_.push_back(s);
  finalized_ = false;
}

void Obstacles::finalize() {
  // Topological identity of a vertex: its mesh node (shared across groups), or itself.
  finalized_ = true;
  std::map<std::pair<const void*, Index>, Index> topo_of_source;
  std::map<std::array<double, 3>, Index> topo_of_position;
  std::vector<Index> topo(vertex_.size());
  for (std::size_t k = 0; k < vertex_.size(); ++k) {
    if (vertex_source_[k].first == nullptr) {
      std::array<double, 3> key{vertex0_[k].x(), vertex0_[k].y(), vertex0_[k].z()};
      topo[k] = topo_of_position.emplace(key, static_cast<Index>(k)).first->second;
      continue;
    }
    auto it = topo_of_source.emplace(vertex_source_[k], static_cast<Index>(k)).first;
    topo[k] = it->second;
  }
  const double eps = 1e-6;
  std::vector<char> vertex_sharp(vertex_.size(), 0);
  std::map<Index, Index> vertex_owner;  // topo vertex -> first primitive
  if (dim_ == 3) {
    std::map<std::pair<Index, Index>, std::vector<std::pair<Index, int>>> edges;
    for (Index t = 0; t < static_cast<Index>(triangles_.size()); ++t)
      for (int k = 0; k < 3; ++k) {
        Index a = topo[triangles_[t].v[k]], b = topo[triangles_[t].v[(k + 1) % 3]];
        edges[{std::min(a, b), std::max(a, b)}].emplace_back(t, k);
      }
    for (auto& tri : triangles_) tri.use_edge = {false, false, false};
    for (const auto& [e, list] : edges) {
      bool sharp = list.size() != 2;
      if (list.size() == 2) {
        const Triangle& t1 = triangles_[list[0].first];
        const Triangle& t2 = triangles_[list[1].first];
        Vec3 pe = vertex0_[t1.v[list[0].second]];
        Vec3 opp2 = vertex0_[t2.v[(list[1].second + 2) % 3]];
        Vec3 opp1 = vertex0_[t1.v[(list[0].second + 2) % 3]];
        double len = (opp2 - pe).norm();
        // Convex seen from the grains: each face's far vertex lies behind the other's plane.
        sharp = (opp2 - pe).dot(t1.n_in) < -eps * len ||
                (opp1 - pe).dot(t2.n_in) < -eps * (opp1 - pe).norm();
      }
      triangles_[list[0].first].use_edge[list[0].second] = sharp;
      if (sharp) vertex_sharp[e.first] = vertex_sharp[e.second] = 1;
    }
    for (Index t = 0; t < static_cast<Index>(triangles_.size()); ++t)
      for (int k = 0; k < 3; ++k) vertex_owner.emplace(topo[triangles_[t].v[k]], t);
    for (Index t = 0; t < static_cast<Index>(triangles_.size()); ++t)
      for (int k = 0; k < 3; ++k) {
        Index tv = topo[triangles_[t].v[k]];
        triangles_[t].use_vertex[k] = vertex_sharp[tv] && vertex_owner[tv] == t;
      }
  } else {
    std::map<Index, std::vector<std::pair<Index, int>>> verts;
    for (Index s = 0; s < static_cast<Index>(segments_.size()); ++s)
      for (int k = 0; k < 2; ++k) verts[topo[segments_[s].v[k]]].emplace_back(s, k);
    for (auto& seg : segments_) seg.use_vertex = {false, false};
    for (const auto& [v, list] : verts) {
      bool sharp = list.size() != 2;
      if (list.size() == 2) {
        const Segment& s1 = segments_[list[0].first];
        const Segment& s2 = segments_[list[1].first];
        Vec3 pv = vertex0_[s1.v[list[0].second]];
        Vec3 o2 = vertex0_[s2.v[1 - list[1].second]];
        Vec3 o1 = vertex0_[s1.v[1 - list[0].second]];
        sharp = (o2 - pv).dot(s1.n_in) < -eps * (o2 - pv).norm() ||
                (o1 - pv).dot(s2.n_in) < -eps * (o1 - pv).norm();
      }
      segments_[list[0].first].use_vertex[list[0].second] = sharp;
    }
  }
}

void Obstacles::update(double t) {
  t_ = t;
  for (auto& p : planes_) {
    const auto& drv = groups_[p.group].driver;
    p.p = drv && drv->moves_geometry() ? Vec3(p.p0 + drv->displacement(p.p0, t)) : p.p0;
  }
  for (std::size_t k = 0; k < vertex_.size(); ++k) {
    const auto& drv = groups_[vertex_group_[k]].driver;
    vertex_[k] = drv && drv->moves_geometry()
                     ? Vec3(vertex0_[k] + drv->displacement(vertex0_[k], t))
                     : vertex0_[k];
  }
}

Vec3 Obstacles::point_velocity(int g, const Vec3& q, const Vec3& n, double h) const {
  const auto& drv = groups_[g].driver;
  if (!drv) return Vec3::Zero();
  Vec3 u = Vec3::Zero();
  Vec3 p0 = q;
  if (drv->moves_geometry()) {
    p0 = q - drv->displacement(q, t_);
    u = (drv->displacement(p0, t_ + h) - drv->displacement(p0, t_)) / h;
  }
  Vec3 vs = drv->surface_velocity(p0, t_);
  return u + vs - vs.dot(n) * n;
}

double Obstacles::max_displacement_since(double t_ref) const {
  double m = 0.0;
  for (const auto& p : planes_) {
    const auto& drv = groups_[p.group].driver;
    if (drv && drv->moves_geometry())
      m = std::max(m, (drv->displacement(p.p0, t_) - drv->displacement(p.p0, t_ref)).norm());
  }
  for (std::size_t k = 0; k < vertex_.size(); ++k) {
    const auto& drv = groups_[vertex_group_[k]].driver;
    if (drv && drv->moves_geometry())
      m = std::max(
          m, (drv->displacement(vertex0_[k], t_) - drv->displacement(vertex0_[k], t_ref)).norm());
  }
  for (Index k = 0; k < static_cast<Index>(finites_.size()); ++k) {
    const auto& drv = groups_[finites_[k].group].driver;
    if (!drv || !drv->moves_geometry()) continue;
    for (const Vec3& p : finite_samples(k))
      m = std::max(m, (drv->displacement(p, t_) - drv->displacement(p, t_ref)).norm());
  }
  return m;
}

double Obstacles::max_speed(double t, double h) const {
  double m = 0.0;
  auto speed = [&](int g, const Vec3& p0) {
    const auto& drv = groups_[g].driver;
    if (!drv) return 0.0;
    double s = drv->surface_velocity(p0, t).norm();
    if (drv->moves_geometry())
      s += (drv->displacement(p0, t + h) - drv->displacement(p0, t)).norm() / h;
    return s;
  };
  for (const auto& p : planes_) m = std::max(m, speed(p.group, p.p0));
  for (std::size_t k = 0; k < vertex_.size(); ++k)
    m = std::max(m, speed(vertex_group_[k], vertex0_[k]));
  for (Index k = 0; k < static_cast<Index>(finites_.size()); ++k)
    for (const Vec3& p : finite_samples(k)) m = std::max(m, speed(finites_[k].group, p));
  return m;
}

namespace {
/// A feature point q not reported by this primitive is still valid when it is the foot of
/// the perpendicular from p to the face (p exactly above a flat edge of two faces).
inline bool on_normal(const Vec3& p, const Vec3& q, const Vec3& n_in) {
  Vec3 d = p - q;
  return d.dot(n_in) >= (1.0 - 1e-9) * d.norm() && d.dot(n_in) > 0.0;
}
}  // namespace

ClosestPoint Obstacles::closest_on_triangle(Index k, const Vec3& p) const {
  const Triangle& t = triangles_[k];
  auto feature = [&](const Vec3& q, bool use) {
    return ClosestPoint{q, use || on_normal(p, q, t.n_in)};
  };
  const Vec3 &a = vertex_[t.v[0]], &b = vertex_[t.v[1]], &c = vertex_[t.v[2]];
  Vec3 ab = b - a, ac = c - a, ap = p - a;
  double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return feature(a, t.use_vertex[0]);
  Vec3 bp = p - b;
  double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return feature(b, t.use_vertex[1]);
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return feature(a + d1 / (d1 - d3) * ab, t.use_edge[0]);
  Vec3 cp = p - c;
  double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return feature(c, t.use_vertex[2]);
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return feature(a + d2 / (d2 - d6) * ac, t.use_edge[2]);
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return feature(b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b), t.use_edge[1]);
  double den = 1.0 / (va + vb + vc);
  Vec3 q = a + ab * (vb * den) + ac * (vc * den);
  return {q, (p - q).dot(t.n_in) > 0.0};
}

ClosestPoint Obstacles::closest_on_segment(Index k, const Vec3& p) const {
  const Segment& s = segments_[k];
  const Vec3 &a = vertex_[s.v[0]], &b = vertex_[s.v[1]];
  Vec3 ab = b - a;
  double u = (p - a).dot(ab) / ab.squaredNorm();
  if (u <= 0) return {a, s.use_vertex[0] || on_normal(p, a, s.n_in)};
  if (u >= 1) return {b, s.use_vertex[1] || on_normal(p, b, s.n_in)};
  Vec3 q = a + u * ab;
  return {q, (p - q).dot(s.n_in) > 0.0};
}

// ---- finite primitives ------------------------------------------------------------------

void Obstacles::add_rectangle(FiniteKind kind, const Vec3& corner, const Vec3& edge1,
                              const Vec3& edge2, double half_thickness, int group) {
  const double l1 = edge1.norm(), l2 = edge2.norm();
  if (dim_ != 3) throw std::invalid_argument("plates and walls are 3D obstacles");
  if (!(l1 > 0) || !(l2 > 0)) throw std::invalid_argument("a plate or wall edge is zero");
  if (std::abs(edge1.dot(edge2)) > 1e-9 * l1 * l2)
    throw std::invalid_argument("a plate or wall needs orthogonal edges (a rectangle)");
  if (!(half_thickness >= 0)) throw std::invalid_argument("plate half-thickness must be >= 0");
  Finite f;
  f.kind = kind;
  f.o = corner;
  f.e1 = edge1 / l1;
  f.e2 = edge2 / l2;
  f.n = f.e1.cross(f.e2).normalized();
  f.l1 = l1;
  f.l2 = l2;
  f.half_thickness = half_thickness;
  f.group = group;
  push_finite(f);
}

void Obstacles::add_plate(const Vec3& corner, const Vec3& edge1, const Vec3& edge2,
                          double half_thickness, int group) {
  add_rectangle(FiniteKind::plate, corner, edge1, edge2, half_thickness, group);
}

void Obstacles::add_wall(const Vec3& corner, const Vec3& edge1, const Vec3& edge2, int group) {
  add_rectangle(FiniteKind::wall, corner, edge1, edge2, 0.0, group);
}

void Obstacles::add_cylinder(const Vec3& centre, const Vec3& axis, double length, double radius,
                             bool caps, int group) {
  if (dim_ != 3) throw std::invalid_argument("cylinders are 3D obstacles");
  if (!(axis.norm() > 0)) throw std::invalid_argument("cylinder axis is zero");
  if (!(length > 0) || !(radius > 0))
    throw std::invalid_argument("cylinder length and radius must be > 0");
  Finite f;
  f.kind = FiniteKind::cylinder;
  f.o = centre;
  f.e1 = axis.normalized();
  f.e2 = f.e1.unitOrthogonal();
  f.n = f.e1.cross(f.e2);
  f.l1 = length;
  f.l2 = radius;
  f.caps = caps;
  f.group = group;
  push_finite(f);
}

namespace {

ObstacleContact rectangle_contact(const Finite& f, const Vec3& x) {
  const Vec3 d = x - f.o;
  const double s = d.dot(f.e1), u = d.dot(f.e2), w = d.dot(f.n);
  const double cs = std::clamp(s, 0.0, f.l1), cu = std::clamp(u, 0.0, f.l2);
  const Vec3 m = f.o + cs * f.e1 + cu * f.e2;
  const bool two_sided = f.kind == FiniteKind::plate;
  ObstacleContact c;
  if (cs == s && cu == u) {  // over the face
    c.n = two_sided && w < 0 ? Vec3(-f.n) : f.n;
    c.dist = (two_sided ? std::abs(w) : w) - f.half_thickness;
    c.valid = two_sided || w > 0;
  } else {  // over the rim: an edge or a corner
    const Vec3 r = x - m;
    const double len = r.norm();
    c.n = len > 0 ? Vec3(r / len) : (w < 0 && two_sided ? Vec3(-f.n) : f.n);
    c.dist = len - f.half_thickness;
    c.valid = two_sided || w >= 0;
  }
  c.q = m + f.half_thickness * c.n;
  return c;
}

ObstacleContact cylinder_contact(const Finite& f, const Vec3& x) {
  const Vec3 d = x - f.o;
  const double s = d.dot(f.e1), hl = 0.5 * f.l1, R = f.l2;
  const Vec3 radial = d - s * f.e1;
  const double rho = radial.norm();
  const Vec3 er = rho > 0 ? Vec3(radial / rho) : f.e2;
  const double sg = s < 0 ? -1.0 : 1.0;
  const Vec3 end = f.o + sg * hl * f.e1;
  ObstacleContact c;
  c.valid = true;
  const bool inside = std::abs(s) <= hl && rho <= R;
  const bool to_cap = f.caps && (inside ? hl - std::abs(s) < R - rho : rho <= R);
  if (to_cap) {
    c.n = sg * f.e1;
    c.dist = std::abs(s) - hl;
    c.q = end + radial;
  } else if (std::abs(s) <= hl) {  // the side
    c.n = er;
    c.dist = rho - R;
    c.q = f.o + s * f.e1 + R * er;
  } else {  // the rim circle
    c.q = end + R * er;
    const Vec3 r = x - c.q;
    const double len = r.norm();
    c.n = len > 0 ? Vec3(r / len) : Vec3(sg * f.e1);
    c.dist = len;
  }
  return c;
}

}  // namespace

ObstacleContact Obstacles::rest_contact(const Finite& f, const Vec3& x) {
  return f.kind == FiniteKind::cylinder ? cylinder_contact(f, x) : rectangle_contact(f, x);
}

Vec3 Obstacles::displacement(int g, const Vec3& p0) const {
  const auto& drv = groups_[g].driver;
  return drv && drv->moves_geometry() ? drv->displacement(p0, t_) : Vec3::Zero();
}

ObstacleContact Obstacles::closest_on_finite(Index k, const Vec3& x) const {
  const Finite& f = finites_[k];
  const auto& drv = groups_[f.group].driver;
  if (!drv || !drv->moves_geometry()) return rest_contact(f, x);
  // the displacement of the nearest point: from the primitive's reference point, then once
  // more from the nearest point's rest position (the same for a uniform displacement)
  const Vec3 d0 = drv->displacement(f.o, t_);
  ObstacleContact c = rest_contact(f, x - d0);
  const Vec3 d1 = drv->displacement(c.q, t_);
  if (d1 != d0) c = rest_contact(f, x - d1);
  c.q += d1;
  return c;
}

ObstacleContact Obstacles::contact_off_plane(ContactKind kind, Index prim, const Vec3& x,
                                             double r) const {
  ObstacleContact c;
  if (kind == ContactKind::finite) {
    c = closest_on_finite(prim, x);
    c.gap = c.dist - r;
    return c;
  }
  const ClosestPoint cp =
      kind == ContactKind::triangle ? closest_on_triangle(prim, x) : closest_on_segment(prim, x);
  c.q = cp.q;
  const Vec3 d = x - cp.q;
  c.dist = d.norm();
  c.valid = cp.valid;
  const Vec3& n_in =
      kind == ContactKind::triangle ? triangles_[prim].n_in : segments_[prim].n_in;
  c.n = c.dist > 1e-12 * r ? Vec3(d / c.dist) : n_in;
  c.gap = c.dist - r;
  return c;
}

int Obstacles::group_of(ContactKind kind, Index prim) const {
  switch (kind) {
    case ContactKind::plane: return planes_[prim].group;
    case ContactKind::triangle: return triangles_[prim].group;
    case ContactKind::segment: return segments_[prim].group;
    case ContactKind::finite: return finites_[prim].group;
    default: return -1;
  }
}

namespace {

/// The rest sample points of a finite primitive (Obstacles::finite_samples).
std::vector<Vec3> rest_samples(const Finite& f) {
  if (f.kind != FiniteKind::cylinder)
    return {f.o, f.o + f.l1 * f.e1, f.o + f.l2 * f.e2, f.o + f.l1 * f.e1 + f.l2 * f.e2};
  std::vector<Vec3> pts;
  const Vec3 e3 = f.e1.cross(f.e2);
  for (double sg : {-1.0, 1.0}) {
    const Vec3 end = f.o + sg * 0.5 * f.l1 * f.e1;
    pts.push_back(end);
    for (int j = 0; j < 8; ++j) {
      const double phi = j * 0.25 * std::numbers::pi;
      pts.push_back(end + f.l2 * (std::cos(phi) * f.e2 + std::sin(phi) * e3));
    }
  }
  return pts;
}

}  // namespace

void Obstacles::push_finite(const Finite& f) {
  finites_.push_back(f);
  samples_.push_back(rest_samples(f));
  rest_bounds_.emplace_back();
  rest_bounds_.back() = finite_bounds_from_samples(static_cast<Index>(finites_.size()) - 1, false);
}

std::pair<Vec3, Vec3> Obstacles::finite_bounds_from_samples(Index k, bool displaced) const {
  const Finite& f = finites_[k];
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const Vec3& p : finite_samples(k)) {
    const Vec3 x = displaced ? Vec3(p + displacement(f.group, p)) : p;
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const double pad = f.kind == FiniteKind::cylinder ? f.l2 : f.half_thickness;
  return {lo.array() - pad, hi.array() + pad};
}

std::pair<Vec3, Vec3> Obstacles::finite_bounds(Index k) const {
  // a fixed primitive's bounds are its rest bounds (p + 0 = p: the same numbers)
  return finite_moves(k) ? finite_bounds_from_samples(k, true) : rest_bounds_[k];
}

double Obstacles::max_finite_speed(double t, double h) const {
  double m = 0.0;
  for (Index k = 0; k < static_cast<Index>(finites_.size()); ++k) {
    const auto& drv = groups_[finites_[k].group].driver;
    if (!drv || !drv->moves_geometry()) continue;
    for (const Vec3& p : finite_samples(k))
      m = std::max(m, (drv->displacement(p, t + h) - drv->displacement(p, t)).norm() / h);
  }
  return m;
}

}  // namespace sortflow::nscd
