#include "cases/belt_sorter/mass_flow_feed.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "contact_nscd/grain_scene.h"
#include "contact_nscd/shape_keys.h"
#include "core/input_error.h"

namespace sortflow::belt_sorter {

using nscd::GrainSystem;

MassFlowFeed::MassFlowFeed(std::vector<FeedClass> classes, const FeedInlet& inlet,
                           std::uint64_t seed, const GrainSystem& sys)
    : classes_(std::move(classes)),
      inlet_(inlet),
      rng_(seed * 0x9E3779B97F4A7C15ULL + 17),
      class_mass_(classes_.size(), 0.0) {
  for (const auto& s : sys.shapes()) {
    shape_volume_.push_back(s.volume);
    shape_radius_.push_back(s.bounding_radius);
  }
  for (const auto& k : classes_) {
    if (k.shapes.empty()) max_radius_ = std::max(max_radius_, 0.5 * k.d_max);
    for (int s : k.shapes) max_radius_ = std::max(max_radius_, shape_radius_[s]);
  }
  next_ = draw();
}

MassFlowFeed::Next MassFlowFeed::draw() {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Next n;
  double behind = -1e300;
  for (std::size_t k = 0; k < classes_.size(); ++k) {
    const double d = classes_[k].fraction * fed_mass_ - class_mass_[k];
    if (d > behind + 1e-15) {
      behind = d;
      n.cls = static_cast<int>(k);
    }
  }
  const FeedClass& c = classes_[n.cls];
  if (!c.shapes.empty()) {
    const double x = u(rng_);
    std::size_t k = 0;
    while (k + 1 < c.cumulative.size() && x >= c.cumulative[k]) ++k;
    n.shape = c.shapes[k];
    n.radius = shape_radius_[n.shape];
    n.mass = c.density * shape_volume_[n.shape];
    const double u1 = u(rng_), u2 = u(rng_), u3 = u(rng_);
    n.q = nscd::uniform_rotation(u1, u2, u3);
    return n;
  }
  double d = c.d_min + (c.d_max - c.d_min) * u(rng_);
  if (c.normal) {
    std::normal_distribution<double> g(c.d_mean, c.d_std);
    d = std::clamp(g(rng_), c.d_min, c.d_max);
    for (int tries = 0; tries < 100; ++tries) {
      const double x = g(rng_);
      if (x >= c.d_min && x <= c.d_max) {
        d = x;
        break;
      }
    }
  }
  n.radius = 0.5 * d;
  n.mass = nscd::grain_mass(3, n.radius, c.density);
  return n;
}

bool MassFlowFeed::place(GrainSystem& sys, const Next& n) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const nscd::Grains& g = sys.grains();
  const Vec3 lo = inlet_.lo + Vec3::Constant(n.radius), hi = inlet_.hi - Vec3::Constant(n.radius);
  for (int attempt = 0; attempt < inlet_.attempts; ++attempt) {
    Vec3 x;
    for (int d = 0; d < 3; ++d) x[d] = lo[d] + (hi[d] - lo[d]) * u(rng_);
    bool free = true;
    for (Index i = 0; i < g.size() && free; ++i) {
      const double gap = 1e-3 * n.radius;
      free = (g.x[i] - x).squaredNorm() >= std::pow(g.radius[i] + n.radius + gap, 2);
    }
    if (!free) continue;
    const FeedClass& c = classes_[n.cls];
    const Index id = n.shape < 0
                         ? sys.grains().add(x, n.radius, c.density, c.material, inlet_.velocity)
                         : sys.add_cluster(x, n.q, n.shape, c.density, c.material, inlet_.velocity);
    if (id >= Index(class_of_.size())) class_of_.resize(id + 1, -1);
    class_of_[id] = n.cls;
    return true;
  }
  return false;
}

int MassFlowFeed::feed(GrainSystem& sys, double t) {
  if (t < inlet_.t_start) return 0;
  const double due = inlet_.rate * (std::min(t, inlet_.t_end) - inlet_.t_start);
  int n = 0;
  while (due - fed_mass_ >= next_.mass) {
    if (!place(sys, next_)) break;
    fed_mass_ += next_.mass;
    class_mass_[next_.cls] += next_.mass;
    ++fed_count_;
    ++n;
    next_ = draw();
  }
  return n;
}

void MassFlowFeed::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  std::ostringstream rng;
  rng << rng_;  // the standard's text form of the engine: its whole state, exactly
  ck.put(prefix + "rng", rng.str());
  ck.put(prefix + "next/cls", next_.cls);
  ck.put(prefix + "next/shape", next_.shape);
  ck.put(prefix + "next/radius", next_.radius);
  ck.put(prefix + "next/mass", next_.mass);
  ck.put(prefix + "next/q", next_.q);
  ck.put(prefix + "fed_mass", fed_mass_);
  ck.put(prefix + "fed_count", fed_count_);
  ck.put(prefix + "class_mass", class_mass_);
  ck.put(prefix + "class_of", class_of_);
}

void MassFlowFeed::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  std::vector<double> class_mass;
  ck.get(prefix + "class_mass", class_mass);
  if (class_mass.size() != classes_.size())
    throw InputError("checkpoint " + ck.path().string() + ": its feed has " +
                     std::to_string(class_mass.size()) + " classes, the case " +
                     std::to_string(classes_.size()));
  std::istringstream rng(ck.text(prefix + "rng"));
  rng >> rng_;
  if (!rng)
    throw InputError("checkpoint " + ck.path().string() + ": " + prefix +
                     "rng is not a generator's state");
  ck.get(prefix + "next/cls", next_.cls);
  ck.get(prefix + "next/shape", next_.shape);
  ck.get(prefix + "next/radius", next_.radius);
  ck.get(prefix + "next/mass", next_.mass);
  ck.get(prefix + "next/q", next_.q);
  ck.get(prefix + "fed_mass", fed_mass_);
  ck.get(prefix + "fed_count", fed_count_);
  class_mass_ = std::move(class_mass);
  ck.get(prefix + "class_of", class_of_);
}

// ---- keys -----------------------------------------------------------------------------

void declare_feed_keys(CaseSchema& s) {
  s.add("feed.kind")
      .string()
      .choices({"mass_flow", "vibrating"})
      .def_str("mass_flow")
      .doc(
          "feed kind: mass_flow (premixed material generated in an inlet box above the slide) or "
          "vibrating (a batch container lifted above a vibrating feeder plate: [feeder], "
          "[container])");
  s.add("feed.rate")
      .real()
      .positive()
      .def(20.0)
      .unit("g/s")
      .doc("mass flow generated in the inlet");
  s.add("feed.t_start").real().non_negative().def(0.0).unit("s").doc("feed start");
  s.add("feed.t_end").real().positive().def(1e300).unit("s").doc("feed end");
  s.add("feed.inlet_lo")
      .reals()
      .lengths({3})
      .unit("m")
      .doc("mass_flow: inlet box, lower corner (above the slide)");
  s.add("feed.inlet_hi").reals().lengths({3}).unit("m").doc("mass_flow: inlet box, upper corner");
  s.add("feed.velocity")
      .reals()
      .lengths({3})
      .def("[0.0, 0.0, 0.0]")
      .unit("m/s")
      .doc("velocity of new grains");
  s.add("feed.attempts").integer().min(1).def_int(50).doc("placement tries per grain and step");
  s.add("classes.*.material").string().required().doc("material of the class ([materials.<name>])");
  s.add("classes.*.mass_fraction")
      .real()
      .min(0.0, true)
      .max(1.0)
      .required()
      .doc("share of the class in the feed's mass (the classes' fractions sum to 1)");
  s.add("classes.*.diameter")
      .reals()
      .lengths({2})
      .positive()
      .unit("m")
      .doc("sphere diameters [min, max] (required for spheres)");
  s.add("classes.*.distribution")
      .string()
      .choices({"uniform", "normal"})
      .def_str("uniform")
      .doc("number distribution of the diameter in [min, max]: uniform, or normal truncated to it");
  s.add("classes.*.diameter_mean")
      .real()
      .positive()
      .unit("m")
      .doc("normal: mean diameter (default mid-range)");
  s.add("classes.*.diameter_std")
      .real()
      .positive()
      .unit("m")
      .doc("normal: standard deviation (default a quarter of the range)");
  s.add("classes.*.shape")
      .string()
      .doc("a [shapes.<name>] (default: the material's shape keys; none: spheres)");
}

namespace {

/// The class's shapes: `classes.<k>.shape`, else the material's (indices in read_shapes order).
nscd::MaterialShapes class_shapes(const Case& c, const std::string& p,
                                  const std::string& material) {
  if (!c.has(p + "shape")) return nscd::material_shapes(c, material);
  const auto all = c.children("shapes");
  const auto it = std::find(all.begin(), all.end(), c.string(p + "shape"));
  if (it == all.end()) c.fail(p + "shape", "names no [shapes.<name>] table");
  nscd::MaterialShapes ms;
  ms.shape = {static_cast<int>(it - all.begin())};
  ms.cumulative = {1.0};
  return ms;
}

/// The class's table as far as the keys go (material index and density left to the caller).
FeedClass class_keys(const Case& c, const std::string& name,
                     const std::vector<nscd::ClusterShape>& shapes) {
  const std::string p = "classes." + name + ".";
  FeedClass k;
  k.name = name;
  const std::string mat = c.string(p + "material");
  if (!c.has("materials." + mat + ".density"))
    c.fail(p + "material", "names no [materials." + mat + "] table");
  k.density = c.real("materials." + mat + ".density");
  k.fraction = c.real(p + "mass_fraction");
  const nscd::MaterialShapes ms = class_shapes(c, p, mat);
  k.shapes = ms.shape;
  k.cumulative = ms.cumulative;
  for (int s : k.shapes)
    if (s < 0 || s >= int(shapes.size()))
      c.fail(p + "material", "has a shape that names no [shapes.<name>] table");
  if (!k.shapes.empty()) return k;
  if (!c.has(p + "diameter"))
    c.fail(p + "material", "is a material of spheres: classes." + name + ".diameter is required");
  const auto d = c.reals(p + "diameter");
  if (d[0] > d[1]) c.fail(p + "diameter", "must be [min, max] with min <= max");
  k.d_min = d[0];
  k.d_max = d[1];
  k.normal = c.string(p + "distribution") == "normal";
  k.d_mean = c.has(p + "diameter_mean") ? c.real(p + "diameter_mean") : 0.5 * (d[0] + d[1]);
  k.d_std = c.has(p + "diameter_std") ? c.real(p + "diameter_std") : 0.25 * (d[1] - d[0]);
  if (k.normal && (k.d_mean < d[0] || k.d_mean > d[1]))
    c.fail(p + "diameter_mean", "must lie in classes." + name + ".diameter");
  if (k.normal && !(k.d_std > 0))
    c.fail(p + "diameter", "needs min < max (or diameter_std) for a normal distribution");
  return k;
}

std::vector<FeedClass> read_classes(const Case& c, const std::vector<nscd::ClusterShape>& shapes) {
  const auto names = c.children("classes");
  if (names.empty())
    c.fail("classes", "a belt_sorter feed needs [classes.<name>] tables (material, mass_fraction)");
  std::vector<FeedClass> out;
  double total = 0;
  for (const auto& n : names) {
    out.push_back(class_keys(c, n, shapes));
    total += out.back().fraction;
  }
  if (std::abs(total - 1.0) > 1e-9)
    c.fail("classes." + names.back() + ".mass_fraction",
           "makes the classes' mass fractions sum to " + std::to_string(total) + ", not 1");
  return out;
}

}  // namespace

FeedInlet read_inlet(const Case& c) {
  for (const char* k : {"feed.inlet_lo", "feed.inlet_hi"})
    if (!c.has(k)) c.fail(k, "is required for feed.kind = 'mass_flow'");
  FeedInlet in;
  in.lo = nscd::vec3(c.reals("feed.inlet_lo"));
  in.hi = nscd::vec3(c.reals("feed.inlet_hi"));
  in.rate = 1e-3 * c.real("feed.rate");
  in.t_start = c.real("feed.t_start");
  in.t_end = c.real("feed.t_end");
  in.velocity = nscd::vec3(c.reals("feed.velocity"));
  in.attempts = static_cast<int>(c.integer("feed.attempts"));
  return in;
}

double check_feed(const Case& c, const std::vector<nscd::ClusterShape>& shapes) {
  const auto classes = read_classes(c, shapes);
  double r = 0;
  for (const auto& k : classes) {
    if (k.shapes.empty()) r = std::max(r, 0.5 * k.d_max);
    for (int s : k.shapes) r = std::max(r, shapes[s].bounding_radius);
  }
  if (c.string("feed.kind") != "mass_flow") return r;
  const FeedInlet in = read_inlet(c);
  if (in.t_end <= in.t_start) c.fail("feed.t_end", "must be after feed.t_start");
  for (int d = 0; d < 3; ++d)
    if (in.hi[d] - in.lo[d] < 2 * r)
      c.fail("feed.inlet_hi", "makes an inlet box narrower than the feed's largest grain (" +
                                  std::to_string(2 * r) + " m) along " + std::string(1, "xyz"[d]));
  return r;
}

MassFlowFeed read_feed(const Case& c, GrainSystem& sys, const FeedInlet& inlet) {
  std::vector<FeedClass> classes = read_classes(c, sys.shapes());
  for (auto& k : classes)
    k.material = sys.laws().index(c.string("classes." + k.name + ".material"));
  return MassFlowFeed(std::move(classes), inlet, static_cast<std::uint64_t>(c.integer("case.seed")),
                      sys);
}

}  // namespace sortflow::belt_sorter
