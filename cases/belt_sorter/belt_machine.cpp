#include "cases/belt_sorter/belt_machine.h"

#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>

#include "contact_nscd/kinematic_driver.h"

namespace sortflow::belt_sorter {

namespace {

double rad(double deg) {
  return deg * std::numbers::pi / 180.0;
}

void declare_material_key(CaseSchema& s, const std::string& key, const std::string& def,
                          const std::string& what) {
  s.add(key).string().def_str(def).doc("material of the " + what + " (a [materials.<name>] table)");
}

/// A planar quad p0 p1 p2 p3 (in order) as two triangles whose normal to the grains' side is
/// along `n` (the triangles share the corner values, so their vertices merge).
void add_quad(nscd::Obstacles& obs, const std::array<Vec3, 4>& p, const Vec3& n, int group) {
  const bool flip = (p[1] - p[0]).cross(p[2] - p[0]).dot(n) < 0;
  obs.add_triangle(p[0], p[1], p[2], group, flip);
  obs.add_triangle(p[0], p[2], p[3], group, flip);
}

/// A closed prism (parallelepiped) o + a e1 + b e2 + c e3, a, b, c in [0, 1], its faces facing
/// outwards: a finite two-sided plate (or slab) with sharp edges.
void add_prism(nscd::Obstacles& obs, const Vec3& o, const std::array<Vec3, 3>& e, int group) {
  std::array<Vec3, 8> corner;  // corner[a + 2 b + 4 c], computed once so shared vertices are equal
  for (int k = 0; k < 8; ++k)
    corner[k] = o + (k & 1) * e[0] + ((k >> 1) & 1) * e[1] + ((k >> 2) & 1) * e[2];
  for (int k = 0; k < 3; ++k) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      Vec3 n = e[i].cross(e[j]);
      if (n.dot(e[k]) < 0) n = -n;
      if (side == 0) n = -n;
      const int b = side << k, bi = 1 << i, bj = 1 << j;
      add_quad(obs, {corner[b], corner[b | bi], corner[b | bi | bj], corner[b | bj]}, n, group);
    }
  }
}

/// A one-sided planar polygon facing `n`, star-shaped from its first point (a fan of triangles
/// from it).
void add_polygon(nscd::Obstacles& obs, const std::vector<Vec3>& p, const Vec3& n, int group) {
  for (std::size_t k = 1; k + 1 < p.size(); ++k) {
    const bool flip = (p[k] - p[0]).cross(p[k + 1] - p[0]).dot(n) < 0;
    obs.add_triangle(p[0], p[k], p[k + 1], group, flip);
  }
}

void check_material(const Case& c, const std::string& key) {
  const std::string m = c.string(key);
  if (!c.has("materials." + m + ".density")) c.fail(key, "names no [materials." + m + "] table");
}

}  // namespace

double BeltMachine::slide_top_x() const {
  return slide_end_x - slide_length * std::cos(rad(slide_angle));
}
double BeltMachine::slide_top_z() const {
  return slide_drop + slide_length * std::sin(rad(slide_angle));
}

double BeltMachine::slide_surface(double x) const {
  if (x < slide_top_x() || x > slide_end_x) return -std::numeric_limits<double>::infinity();
  return slide_drop + (slide_end_x - x) * std::tan(rad(slide_angle));
}

Place BeltMachine::place(const Vec3& x, double r) const {
  const double half = 0.5 * width + margin;
  if (x.x() < std::min(slide_top_x(), back_x) - margin || x.x() > length + bins_length ||
      std::abs(x.y()) > half || x.z() < bins_floor || x.z() > top + margin)
    return Place::missing;
  if (x.x() > length && x.z() + r < splitter_height)
    return x.x() < splitter_x() ? Place::near_bin : Place::far_bin;
  if (x.x() < length && x.z() + r < -thickness) return Place::missing;
  return Place::machine;
}

std::string BeltMachine::bin_name(Place p) const {
  if (p == Place::missing) return "missing";
  if (p == Place::machine) return "machine";
  return (p == Place::far_bin) == accept_far ? "accept" : "reject";
}

namespace {

void declare_belt_keys(CaseSchema& s) {
  s.add("belt.length")
      .real()
      .positive()
      .def(0.4)
      .unit("m")
      .doc("belt length, tail (x = 0) to head end");
  s.add("belt.width")
      .real()
      .positive()
      .def(0.16)
      .unit("m")
      .doc("belt width (y from -width/2 to width/2)");
  s.add("belt.speed").real().non_negative().def(1.3).unit("m/s").doc("belt surface speed along +x");
  s.add("belt.thickness")
      .real()
      .positive()
      .def(0.01)
      .unit("m")
      .doc("belt slab thickness below its surface");
  s.add("belt.side_wall_height")
      .real()
      .non_negative()
      .def(0.03)
      .unit("m")
      .doc("side walls' height above the belt and the slide (0: none)");
  declare_material_key(s, "belt.material", "belt", "belt");
  declare_material_key(s, "belt.wall_material", "steel", "side walls");
}

void declare_slide_splitter_bins_keys(CaseSchema& s) {
  s.add("slide.length").real().positive().def(0.15).unit("m").doc("slide length along its incline");
  s.add("slide.angle")
      .real()
      .range(0, 80)
      .def(35.0)
      .unit("deg")
      .doc("slide inclination (falling in +x)");
  s.add("slide.end_x")
      .real()
      .non_negative()
      .def(0.03)
      .unit("m")
      .doc("x of the slide's lower edge (over the belt)");
  s.add("slide.drop")
      .real()
      .non_negative()
      .def(0.01)
      .unit("m")
      .doc("height of the slide's lower edge above the belt");
  declare_material_key(s, "slide.material", "steel", "slide");
  s.add("splitter.distance")
      .real()
      .def(0.2)
      .unit("m")
      .doc("splitter edge after the belt's head end, along x");
  s.add("splitter.height")
      .real()
      .def(-0.15)
      .unit("m")
      .doc("height of the splitter edge (belt surface z = 0)");
  s.add("splitter.thickness")
      .real()
      .positive()
      .def(0.002)
      .unit("m")
      .doc("splitter blade thickness");
  declare_material_key(s, "splitter.material", "steel", "splitter");
  s.add("bins.length")
      .real()
      .positive()
      .def(0.8)
      .unit("m")
      .doc("bins' extent after the head end, along x");
  s.add("bins.floor")
      .real()
      .def(-0.4)
      .unit("m")
      .doc("bins' floor height (the machine's lowest point)");
  s.add("bins.accept")
      .string()
      .choices({"far", "near"})
      .def_str("far")
      .doc("which bin is the accept bin: far (beyond the splitter) or near");
  s.add("machine.margin")
      .real()
      .non_negative()
      .def(0.05)
      .unit("m")
      .doc("the machine's bounding region beyond the belt's sides, the slide and the feed");
}

}  // namespace

void declare_machine_keys(CaseSchema& s) {
  declare_belt_keys(s);
  declare_slide_splitter_bins_keys(s);
}

BeltMachine read_machine(const Case& c, double top) {
  BeltMachine m;
  m.length = c.real("belt.length");
  m.width = c.real("belt.width");
  m.speed = c.real("belt.speed");
  m.thickness = c.real("belt.thickness");
  m.wall_height = c.real("belt.side_wall_height");
  m.slide_length = c.real("slide.length");
  m.slide_angle = c.real("slide.angle");
  m.slide_end_x = c.real("slide.end_x");
  m.slide_drop = c.real("slide.drop");
  m.splitter_distance = c.real("splitter.distance");
  m.splitter_height = c.real("splitter.height");
  m.splitter_thickness = c.real("splitter.thickness");
  m.bins_length = c.real("bins.length");
  m.bins_floor = c.real("bins.floor");
  m.accept_far = c.string("bins.accept") == "far";
  m.margin = c.real("machine.margin");
  m.top = std::max(top, m.slide_top_z() + m.wall_height);
  m.belt_material = c.string("belt.material");
  m.wall_material = c.string("belt.wall_material");
  m.slide_material = c.string("slide.material");
  m.splitter_material = c.string("splitter.material");
  if (m.slide_end_x >= m.length)
    c.fail("slide.end_x", "must lie over the belt, before its head end (belt.length)");
  if (m.splitter_distance <= 0 || m.splitter_distance >= m.bins_length)
    c.fail("splitter.distance",
           "puts the splitter outside the machine: it must be in (0, bins.length = " +
               std::to_string(m.bins_length) + ") m after the head end");
  if (m.splitter_height >= 0 || m.splitter_height <= m.bins_floor)
    c.fail("splitter.height",
           "puts the splitter outside the machine: it must be in (bins.floor = " +
               std::to_string(m.bins_floor) + ", 0) m, below the belt and above the bins' floor");
  for (const char* k :
       {"belt.material", "belt.wall_material", "slide.material", "splitter.material"})
    check_material(c, k);
  return m;
}

void check_machine(const Case& c, double top) {
  read_machine(c, top);
}

void build_machine(const BeltMachine& m, nscd::GrainSystem& sys) {
  nscd::Obstacles& obs = sys.obstacles();
  auto& laws = sys.laws();
  const double hw = 0.5 * m.width;
  const int belt =
      obs.add_group("belt", laws.index(m.belt_material),
                    std::make_unique<nscd::SurfaceVelocityDriver>(Vec3(m.speed, 0, 0)));
  // One-sided rectangles, not closed prisms: the obstacles report a sharp edge to every grain
  // near it, also to one over the neighbouring face (a prism's head edge, owned by its front
  // face, would act as a bump under a grain still on the belt); a grain reaches these only from
  // above.
  add_quad(obs, {Vec3(0, -hw, 0), Vec3(m.length, -hw, 0), Vec3(m.length, hw, 0), Vec3(0, hw, 0)},
           Vec3(0, 0, 1), belt);
  if (m.wall_height > 0) {
    const int walls = obs.add_group("side_walls", laws.index(m.wall_material));
    for (const double side : {-1.0, 1.0}) {
      const double y = side * hw;
      const std::vector<Vec3> p{Vec3(m.slide_top_x(), y, -m.thickness),
                                Vec3(m.length, y, -m.thickness), Vec3(m.length, y, m.wall_height),
                                Vec3(m.slide_end_x, y, m.slide_drop + m.wall_height),
                                Vec3(m.slide_top_x(), y, m.slide_top_z() + m.wall_height)};
      add_polygon(obs, p, Vec3(0, -side, 0), walls);
    }
  }
  const int slide = obs.add_group("slide", laws.index(m.slide_material));
  const double a = rad(m.slide_angle);
  const Vec3 up_slope(-std::cos(a) * m.slide_length, 0, std::sin(a) * m.slide_length);
  const Vec3 normal(std::sin(a), 0, std::cos(a));
  const Vec3 lower(m.slide_end_x, -hw, m.slide_drop), across(0, m.width, 0);
  add_quad(obs, {lower, lower + across, lower + across + up_slope, lower + up_slope}, normal,
           slide);
  const int splitter = obs.add_group("splitter", laws.index(m.splitter_material));
  const double bw = m.width + 2 * m.margin;
  add_prism(obs, Vec3(m.splitter_x() - 0.5 * m.splitter_thickness, -0.5 * bw, m.bins_floor),
            {Vec3(m.splitter_thickness, 0, 0), Vec3(0, bw, 0),
             Vec3(0, 0, m.splitter_height - m.bins_floor)},
            splitter);
}

void build_feeder(const FeederGeometry& f, nscd::GrainSystem& sys) {
  nscd::Obstacles& obs = sys.obstacles();
  const double a = rad(f.angle), hw = 0.5 * f.width;
  auto vib = std::make_unique<nscd::OscillationDriver>(f.frequency, f.corners ? 0.0 : f.amplitude,
                                                       Vec3(std::cos(a), 0, std::sin(a)));
  if (f.corners)
    vib->set_corner_amplitudes(Vec3(f.back_x, -hw, f.z), Vec3(1, 0, 0), f.end_x - f.back_x,
                               Vec3(0, 1, 0), f.width, f.corner_amplitudes);
  const int feeder = obs.add_group("feeder", sys.laws().index(f.material), std::move(vib));
  const Vec3 b0(f.back_x, -hw, f.z), b1(f.back_x, hw, f.z), e0(f.end_x, -hw, f.z),
      e1(f.end_x, hw, f.z);
  const Vec3 up(0, 0, f.wall_height);
  add_quad(obs, {b0, e0, e1, b1}, Vec3(0, 0, 1), feeder);
  add_quad(obs, {b0, e0, e0 + up, b0 + up}, Vec3(0, 1, 0), feeder);
  add_quad(obs, {b1, e1, e1 + up, b1 + up}, Vec3(0, -1, 0), feeder);
  add_quad(obs, {b0, b1, b1 + up, b0 + up}, Vec3(1, 0, 0), feeder);
  const int box = obs.add_group("container", sys.laws().index(f.container_material),
                                std::make_unique<nscd::TranslationDriver>(
                                    Vec3(0, 0, f.lift_speed), f.lift_start, f.lift_end));
  const double cw = hw - 0.001, z0 = f.z + f.gap, z1 = z0 + f.height;
  const Vec3 c00(f.container_x0, -cw, z0), c10(f.container_x1, -cw, z0),
      c01(f.container_x0, cw, z0), c11(f.container_x1, cw, z0), h(0, 0, z1 - z0);
  add_quad(obs, {c00, c10, c10 + h, c00 + h}, Vec3(0, 1, 0), box);
  add_quad(obs, {c01, c11, c11 + h, c01 + h}, Vec3(0, -1, 0), box);
  add_quad(obs, {c00, c01, c01 + h, c00 + h}, Vec3(1, 0, 0), box);
  add_quad(obs, {c10, c11, c11 + h, c10 + h}, Vec3(-1, 0, 0), box);
}

void write_machine_vtk(const nscd::Obstacles& obstacles, const std::string& path) {
  std::ofstream out(path);
  out.precision(9);
  const auto& v = obstacles.vertices();
  const auto& t = obstacles.triangles();
  out << "# vtk DataFile Version 3.0\nsortflow belt_sorter machine\nASCII\nDATASET POLYDATA\n";
  out << "POINTS " << v.size() << " double\n";
  for (const Vec3& p : v) out << p.x() << " " << p.y() << " " << p.z() << "\n";
  out << "POLYGONS " << t.size() << " " << 4 * t.size() << "\n";
  for (const auto& tri : t) out << "3 " << tri.v[0] << " " << tri.v[1] << " " << tri.v[2] << "\n";
  out << "CELL_DATA " << t.size() << "\nSCALARS group int 1\nLOOKUP_TABLE default\n";
  for (const auto& tri : t) out << tri.group << "\n";
}

}  // namespace sortflow::belt_sorter
