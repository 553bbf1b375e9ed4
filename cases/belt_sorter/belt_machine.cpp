#include "cases/belt_sorter/belt_machine.h"

#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>

#include "cases/common/obstacle_writer.h"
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
  s.add("belt.pulley_radius")
      .real()
      .non_negative()
      .def(0.03)
      .unit("m")
      .doc("head pulley radius, turning at the belt's speed (0: none, a sharp head edge)");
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
  m.pulley_radius = c.real("belt.pulley_radius");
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
  const Vec3 ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
  // Finite analytic primitives (contact_nscd/obstacles.h), no triangles: a plate or wall reports
  // its rim only to a grain beyond it, so the belt's head edge is no bump under a grain still on
  // the belt, and a plate pushes from both sides.
  const int belt =
      obs.add_group("belt", laws.index(m.belt_material),
                    std::make_unique<nscd::SurfaceVelocityDriver>(Vec3(m.speed, 0, 0)));
  // the belt's top run: a plate of zero half-thickness (its rim a sharp edge) in z = 0
  obs.add_plate(Vec3(0, -hw, 0), m.length * ex, m.width * ey, 0.0, belt);
  if (m.pulley_radius > 0) {
    // the head pulley: a cylinder under the head end, tangent to the belt at x = L, turning so
    // that its top moves at the belt's speed (omega = V / R about +y)
    const double r = m.pulley_radius;
    const int pulley = obs.add_group(
        "pulley", laws.index(m.belt_material),
        std::make_unique<nscd::RotationDriver>(Vec3(0, m.speed / r, 0), Vec3(m.length, 0, -r)));
    obs.add_cylinder(Vec3(m.length, 0, -r), ey, m.width, r, true, pulley);
  }
  const double a = rad(m.slide_angle);
  const Vec3 up_slope(-std::cos(a) * m.slide_length, 0, std::sin(a) * m.slide_length);
  const Vec3 normal(std::sin(a), 0, std::cos(a));
  if (m.wall_height > 0) {
    // one-sided walls facing the belt (a grain never reaches their outside): over the belt from
    // the slide's lower edge to the head end, from the belt's underside to `height`; along the
    // slide, `height` above it (normal to it); under the slide's lower edge, down to the belt's
    // underside
    const int walls = obs.add_group("side_walls", laws.index(m.wall_material));
    for (const double side : {-1.0, 1.0}) {
      const double y = side * hw;
      // its front side edge1 x edge2 must face the belt (-side y)
      auto wall = [&](const Vec3& o, const Vec3& e1, const Vec3& e2) {
        if (e1.cross(e2).y() * side < 0)
          obs.add_wall(o, e1, e2, walls);
        else
          obs.add_wall(o, e2, e1, walls);
      };
      wall(Vec3(m.slide_end_x, y, -m.thickness), (m.length - m.slide_end_x) * ex,
           (m.wall_height + m.thickness) * ez);
      wall(Vec3(m.slide_end_x, y, m.slide_drop), up_slope, m.wall_height * normal);
      wall(Vec3(m.slide_top_x(), y, -m.thickness), (m.slide_end_x - m.slide_top_x()) * ex,
           (m.slide_drop + m.thickness) * ez);
    }
  }
  // the slide: a plate of zero half-thickness from its lower edge up the incline
  const int slide = obs.add_group("slide", laws.index(m.slide_material));
  obs.add_plate(Vec3(m.slide_end_x, -hw, m.slide_drop), m.width * ey, up_slope, 0.0, slide);
  // the splitter blade: a plate of half-thickness t/2 at x = L + distance, across the bins; its
  // rounded top reaches the splitter's edge height
  const int splitter = obs.add_group("splitter", laws.index(m.splitter_material));
  const double bw = m.width + 2 * m.margin, h = 0.5 * m.splitter_thickness;
  obs.add_plate(Vec3(m.splitter_x(), -0.5 * bw, m.bins_floor), bw * ey,
                (m.splitter_height - h - m.bins_floor) * ez, h, splitter);
}

void build_feeder(const FeederGeometry& f, nscd::GrainSystem& sys) {
  nscd::Obstacles& obs = sys.obstacles();
  const double a = rad(f.angle), hw = 0.5 * f.width;
  auto vib = std::make_unique<nscd::OscillationDriver>(f.frequency, f.corners ? 0.0 : f.amplitude,
                                                       Vec3(std::cos(a), 0, std::sin(a)));
  if (f.corners)
    vib->set_corner_amplitudes(Vec3(f.back_x, -hw, f.z), Vec3(1, 0, 0), f.end_x - f.back_x,
                               Vec3(0, 1, 0), f.width, f.corner_amplitudes);
  // two-sided plates of zero half-thickness, moved by the drivers: the feeder's floor and walls
  // (vibrating), the container's four walls (lifted); two-sided, so a grain in front of the
  // container cannot enter it through its front wall
  const int feeder = obs.add_group("feeder", sys.laws().index(f.material), std::move(vib));
  const Vec3 b0(f.back_x, -hw, f.z), along(f.end_x - f.back_x, 0, 0), across(0, f.width, 0);
  const Vec3 up(0, 0, f.wall_height);
  obs.add_plate(b0, along, across, 0.0, feeder);
  obs.add_plate(b0, along, up, 0.0, feeder);
  obs.add_plate(b0 + across, along, up, 0.0, feeder);
  obs.add_plate(b0, across, up, 0.0, feeder);
  const int box = obs.add_group("container", sys.laws().index(f.container_material),
                                std::make_unique<nscd::TranslationDriver>(
                                    Vec3(0, 0, f.lift_speed), f.lift_start, f.lift_end));
  const double cw = hw - 0.001, z0 = f.z + f.gap, z1 = z0 + f.height;
  const Vec3 c00(f.container_x0, -cw, z0), c10(f.container_x1, -cw, z0),
      c01(f.container_x0, cw, z0), h(0, 0, z1 - z0);
  const Vec3 cx(f.container_x1 - f.container_x0, 0, 0), cy(0, 2 * cw, 0);
  obs.add_plate(c00, cx, h, 0.0, box);
  obs.add_plate(c01, cx, h, 0.0, box);
  obs.add_plate(c00, cy, h, 0.0, box);
  obs.add_plate(c10, cy, h, 0.0, box);
}

void write_machine_vtk(const nscd::Obstacles& obstacles, const std::string& path) {
  const cases::ObstacleSurface surface = cases::obstacle_surface(obstacles, obstacles.time());
  std::ofstream out(path);
  out.precision(9);
  const std::size_t n = surface.triangles.size();
  out << "# vtk DataFile Version 3.0\nsortflow belt_sorter machine\nASCII\nDATASET POLYDATA\n";
  out << "POINTS " << 3 * n << " double\n";
  for (const auto& tri : surface.triangles)
    for (const Vec3& p : tri) out << p.x() << " " << p.y() << " " << p.z() << "\n";
  out << "POLYGONS " << n << " " << 4 * n << "\n";
  for (std::size_t k = 0; k < n; ++k)
    out << "3 " << 3 * k << " " << 3 * k + 1 << " " << 3 * k + 2 << "\n";
  out << "CELL_DATA " << n << "\nSCALARS group int 1\nLOOKUP_TABLE default\n";
  for (const int g : surface.group) out << g << "\n";
}

}  // namespace sortflow::belt_sorter
