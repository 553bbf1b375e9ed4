#!/usr/bin/python3
"""The belt sorter's transport, side by side: LIGGGHTS (soft-sphere DEM) and sortflow (NSCD).

The stream (issue 19 item 5, docs/PERFORMANCE.md "Belt stream: sortflow and LIGGGHTS"): spheres
of two classes fed by a mass-flow inlet over a slide onto a conveyor belt, carried to its head
end, thrown into free flight and removed where they land. The machine's numbers are read from
the sortflow case file (default cases/belt_sorter/demo.toml, its [belt], [slide], [feed],
[bins], [materials.*] and [contact.*] tables) so both codes run the same stream:

  * LIGGGHTS (Debian `liggghts`, 3.8.0): Hertz normal, history (Mindlin) tangential, epsd2
    rolling resistance, per pair the restitution, sliding and rolling friction of the case;
    reduced Young's modulus 10 MPa and Poisson 0.25 (the settled-pile peer's setting,
    docs/PERFORMANCE.md "Peers and targets"), time step 20 % of the Rayleigh time of the smallest
    sphere; the belt a mesh with surface_vel, the slide and the walls meshes (STL written here),
    insert/rate/region with the case's rate and diameter classes, the grains that leave the
    machine deleted (non-periodic box, lost atoms ignored);
  * sortflow: `sortflow run CASE` with the same threads.

Printed: the simulated time, both wall times, grains fed, particle-steps per second (LIGGGHTS:
atom-steps; sortflow: grain-steps of its step), the real-time factor and the ratio; then one
`RESULT belt_stream ...` line.

Usage (after scripts/install-peers):

    bench/peers/belt_stream/run.py                       # demo.toml, 1 thread each
    bench/peers/belt_stream/run.py --case cases/belt_sorter/brick.toml --end 10
    bench/peers/belt_stream/run.py --liggghts-only       # the LIGGGHTS side only

Runs in build/peers/belt_stream/ (override with --work).
"""
import argparse
import math
import os
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]

YOUNG = 1.0e7  # Pa, reduced (the settled-pile peer's setting)
POISSON = 0.25
RAYLEIGH_FRACTION = 0.2
# LIGGGHTS's random seeds must be primes > 10000 (one per particle template)
PRIMES = [15485863, 15485867, 15485917, 15485927, 15485933, 15485941, 15485959, 15485989,
          15485993, 15486013, 15486041, 15486047, 15486059, 15486071, 15486101, 15486139,
          15486157, 15486173, 15486181, 15486193]


def quad(f, *p):
    """The STL facets of the convex polygon p (a fan from its first vertex)."""
    for tri in ((p[0], p[i], p[i + 1]) for i in range(1, len(p) - 1)):
        f.write(" facet normal 0 0 0\n  outer loop\n")
        for v in tri:
            f.write("   vertex %.9g %.9g %.9g\n" % tuple(v))
        f.write("  endloop\n endfacet\n")


def write_stl(path, name, quads):
    with open(path, "w") as f:
        f.write("solid %s\n" % name)
        for q in quads:
            quad(f, *q)
        f.write("endsolid %s\n" % name)


def rayleigh_time(r, rho):
    g = YOUNG / (2.0 * (1.0 + POISSON))
    return math.pi * r * math.sqrt(rho / g) / (0.1631 * POISSON + 0.8766)



def get(table, dotted, default=None):
    """A key of the resolved case by dotted name (`sortflow check` fills in every default, so the
    peer repeats none of cases/belt_sorter's); `default` only for keys a case may lack."""
    node = table
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            if default is None:
                raise SystemExit("belt_stream: the resolved case has no %s" % dotted)
            return default
        node = node[part]
    return node


def resolved_case(path):
    """The case with every default filled in, as `sortflow check CASE` prints it."""
    p = subprocess.run([str(sortflow_exe()), "check", str(path)], check=True, capture_output=True, text=True)
    return tomllib.loads(p.stdout)


def sortflow_exe():
    return Path(os.environ.get("SORTFLOW", REPO / "build" / "sortflow"))


class Machine:
    """The numbers of cases/belt_sorter/belt_machine.h and mass_flow_feed.h, with their defaults."""

    def __init__(self, case, end):
        self.L = get(case, "belt.length")
        self.W = get(case, "belt.width")
        self.V = get(case, "belt.speed")
        self.thick = get(case, "belt.thickness")
        self.wall_h = get(case, "belt.side_wall_height")
        self.slide_len = get(case, "slide.length")
        self.slide_angle = math.radians(get(case, "slide.angle"))
        self.slide_end_x = get(case, "slide.end_x")
        self.slide_drop = get(case, "slide.drop")
        self.split_dist = get(case, "splitter.distance")
        self.split_h = get(case, "splitter.height")
        self.bins_len = get(case, "bins.length")
        self.bins_floor = get(case, "bins.floor")
        self.margin = get(case, "machine.margin")
        self.rate = get(case, "feed.rate") * 1e-3  # kg/s
        self.t_start = get(case, "feed.t_start")
        self.t_end = min(get(case, "feed.t_end"), end)
        self.inlet_lo = get(case, "feed.inlet_lo")
        self.inlet_hi = get(case, "feed.inlet_hi")
        self.v0 = get(case, "feed.velocity")
        self.gravity = get(case, "grains.gravity")
        self.materials = case.get("materials", {})
        self.classes = []
        for name, k in case.get("classes", {}).items():
            if "shape" in k or "shape" in self.materials.get(k["material"], {}):
                raise SystemExit("belt_stream: class %s has a shape; the peer runs spheres only" % name)
            d = k["diameter"]
            if k["distribution"] != "uniform":
                raise SystemExit("belt_stream: class %s: only uniform diameters are mapped" % name)
            self.classes.append((name, k["material"], k["mass_fraction"], d[0], d[1]))
        if not self.classes:
            raise SystemExit("belt_stream: the case has no [classes.*]")
        self.obstacle_materials = {
            "belt": get(case, "belt.material"),
            "walls": get(case, "belt.wall_material"),
            "slide": get(case, "slide.material"),
            "splitter": get(case, "splitter.material"),
        }

    def slide_top(self):
        return (self.slide_end_x - self.slide_len * math.cos(self.slide_angle),
                self.slide_drop + self.slide_len * math.sin(self.slide_angle))

    def meshes(self):
        """The machine's surfaces as quads (the top surfaces the grains touch)."""
        L, hw, t, h = self.L, 0.5 * self.W, self.thick, self.wall_h
        x0, z0 = self.slide_top()
        belt = [((0, -hw, 0), (L, -hw, 0), (L, hw, 0), (0, hw, 0)),
                ((L, -hw, -t), (L, hw, -t), (L, hw, 0), (L, -hw, 0))]
        walls = []
        for y in (-hw, hw):
            walls.append(((x0, y, -t), (L, y, -t), (L, y, h), (self.slide_end_x, y, self.slide_drop + h)))
            walls.append(((x0, y, -t), (self.slide_end_x, y, self.slide_drop + h), (x0, y, z0 + h)))
        slide = [((self.slide_end_x, -hw, self.slide_drop), (self.slide_end_x, hw, self.slide_drop),
                  (x0, hw, z0), (x0, -hw, z0))]
        xs = L + self.split_dist
        # the blade above the box's floor only (LIGGGHTS needs its meshes inside the box)
        zs = self.box()[4]
        splitter = [((xs, -hw - self.margin, zs), (xs, hw + self.margin, zs),
                     (xs, hw + self.margin, self.split_h), (xs, -hw - self.margin, self.split_h))]
        return {"belt": belt, "walls": walls, "slide": slide, "splitter": splitter}

    def box(self):
        x0, z0 = self.slide_top()
        top = max(self.inlet_hi[2], z0 + self.wall_h) + self.margin
        hw = 0.5 * self.W + self.margin
        # Grains are deleted (lost through the non-periodic box) below the splitter's edge:
        # sortflow bins them when their lowest point is a grain size below it.
        return (x0 - self.margin, self.L + self.bins_len, -hw, hw, self.split_h - 0.01, top)


def pair_table(case, types):
    """e, mu, mu_r for every pair of LIGGGHTS types from the case's [contact.*] tables."""
    default = None
    pairs = {}
    for name, k in case.get("contact", {}).items():
        vals = (k.get("e", 0.0), k.get("mu", 0.0), k.get("mu_r", 0.0))
        if "materials" in k:
            a, b = k["materials"]
            pairs[(a, b)] = pairs[(b, a)] = vals
        else:
            default = vals
    table = []
    for a in types:
        row = []
        for b in types:
            v = pairs.get((a, b), default)
            if v is None:
                raise SystemExit("belt_stream: no contact law for %s-%s in the case" % (a, b))
            row.append(v)
        table.append(row)
    return table


def liggghts_input(case, m, end, ranks, work):
    types = []
    for _, mat, *_ in m.classes:
        if mat not in types:
            types.append(mat)
    for mat in m.obstacle_materials.values():
        if mat not in types:
            types.append(mat)
    tid = {mat: i + 1 for i, mat in enumerate(types)}
    table = pair_table(case, types)
    n = len(types)

    def peratomtypepair(idx):
        return " ".join("%.6g" % max(table[i][j][idx], 1e-6 if idx == 0 else 0.0)
                        for i in range(n) for j in range(n))

    r_min = min(c[3] for c in m.classes) / 2
    r_max = max(c[4] for c in m.classes) / 2
    rho_min = min(get(case, "materials.%s.density" % c[1]) for c in m.classes)
    dt = RAYLEIGH_FRACTION * rayleigh_time(r_min, rho_min)
    for name, quads in m.meshes().items():
        write_stl(work / ("%s.stl" % name), name, quads)
    # Each class's uniform number distribution of diameters in 5 templates (bin centres), with
    # their mass shares (number share x d^3).
    templates, fractions = [], []
    primes = iter(PRIMES)
    for k, (name, mat, frac, d0, d1) in enumerate(m.classes):
        centres = [d0 + (i + 0.5) * (d1 - d0) / 5 for i in range(5)]
        w = [c ** 3 for c in centres]
        for i, c in enumerate(centres):
            tname = "t%d_%d" % (k, i)
            rho = get(case, "materials.%s.density" % mat)
            templates.append("fix %s all particletemplate/sphere %d atom_type %d density constant %.6g "
                             "radius constant %.6g" % (tname, next(primes), tid[mat], rho, c / 2))
            fractions.append((tname, frac * w[i] / sum(w)))
    fed_mass = m.rate * max(m.t_end - m.t_start, 0.0)
    box = m.box()
    g = m.gravity
    gn = math.sqrt(sum(x * x for x in g))
    steps = int(round(end / dt))
    skin = r_min
    lines = [
        "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
        "communicate single vel yes", "units si",
        "processors %s" % ("%d 1 1" % ranks),
        "region domain block %.6g %.6g %.6g %.6g %.6g %.6g units box" % box,
        "create_box %d domain" % n,
        "neighbor %.6g bin" % skin,
        "neigh_modify delay 0 binsize %.6g" % (2 * r_max + skin),
        "fix m1 all property/global youngsModulus peratomtype " + " ".join(["%g" % YOUNG] * n),
        "fix m2 all property/global poissonsRatio peratomtype " + " ".join(["%g" % POISSON] * n),
        "fix m3 all property/global coefficientRestitution peratomtypepair %d %s" % (n, peratomtypepair(0)),
        "fix m4 all property/global coefficientFriction peratomtypepair %d %s" % (n, peratomtypepair(1)),
        "fix m5 all property/global coefficientRollingFriction peratomtypepair %d %s" % (n, peratomtypepair(2)),
        "pair_style gran model hertz tangential history rolling_friction epsd2",
        "pair_coeff * *",
        "timestep %.6g" % dt,
        "fix gravi all gravity %.6g vector %.6g %.6g %.6g" % (gn, g[0] / gn, g[1] / gn, g[2] / gn),
        "fix belt all mesh/surface file belt.stl type %d surface_vel %.6g 0 0" % (tid[m.obstacle_materials["belt"]], m.V),
        "fix walls all mesh/surface file walls.stl type %d" % tid[m.obstacle_materials["walls"]],
        "fix slide all mesh/surface file slide.stl type %d" % tid[m.obstacle_materials["slide"]],
        "fix splitter all mesh/surface file splitter.stl type %d" % tid[m.obstacle_materials["splitter"]],
        "fix wallgran all wall/gran model hertz tangential history rolling_friction epsd2 mesh n_meshes 4 "
        "meshes belt walls slide splitter",
    ] + templates + [
        "fix pdd all particledistribution/discrete/massbased 32452843 %d %s"
        % (len(fractions), " ".join("%s %.9g" % f for f in fractions)),
        "region inlet block %.6g %.6g %.6g %.6g %.6g %.6g units box"
        % (m.inlet_lo[0], m.inlet_hi[0], m.inlet_lo[1], m.inlet_hi[1], m.inlet_lo[2], m.inlet_hi[2]),
        "fix ins all insert/rate/region seed 49979687 distributiontemplate pdd mass %.9g massrate %.9g "
        "insert_every %d overlapcheck yes all_in yes vel constant %.6g %.6g %.6g region inlet"
        % (fed_mass, m.rate, max(1, int(round(0.01 / dt))), *m.v0),
        "fix integr all nve/sphere",
        "compute rke all erotate/sphere",
        "thermo_style custom step atoms ke c_rke cpu",
        "thermo %d" % max(1, steps // 20),
        "thermo_modify lost ignore norm no",
        "run %d" % steps,
    ]
    (work / "in.belt").write_text("\n".join(lines) + "\n")
    return dt, steps


def run_liggghts(case, m, end, ranks, work):
    work.mkdir(parents=True, exist_ok=True)
    dt, steps = liggghts_input(case, m, end, ranks, work)
    cmd = ["liggghts", "-in", "in.belt", "-log", "log.liggghts", "-nocite", "-screen", "screen.txt"]  # (-screen none crashes 3.8.0)
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    t0 = time.monotonic()
    subprocess.run(cmd, cwd=work, check=True)
    wall = time.monotonic() - t0
    log = (work / "log.liggghts").read_text()
    loop = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    # atom-steps from the thermo table (atoms at each thermo line, trapezoid over the steps)
    rows = re.findall(r"^\s+(\d+)\s+(\d+)\s+[0-9.eE+-]+\s+[0-9.eE+-]+\s+[0-9.eE+-]+\s*$", log, re.M)
    pts = [(int(a), int(b)) for a, b in rows]
    atom_steps = sum(0.5 * (pts[i][1] + pts[i + 1][1]) * (pts[i + 1][0] - pts[i][0]) for i in range(len(pts) - 1))
    inserted = re.findall(r"a total of (\d+) particle templates", log)
    return {"wall": wall, "loop": float(loop.group(1)) if loop else float("nan"), "dt": dt, "steps": steps,
            "atom_steps": atom_steps, "fed": int(inserted[-1]) if inserted else 0}


def run_sortflow(case_path, end, threads, work):
    """sortflow on the same stream; like the LIGGGHTS side it writes no time series (one output
    at the end: output.interval = end), so both time the transport alone."""
    exe = sortflow_exe()
    out = work / ("sortflow_t%d" % threads)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    cmd = [str(exe), "run", str(case_path), "--out", str(out), "--set", "time.end=%g" % end,
           "--set", "output.interval=%g" % end, "--set", "nscd.threads=%d" % threads]
    t0 = time.monotonic()
    p = subprocess.run(cmd, check=True, env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    fed = re.search(r"fed (\d+) grains", p.stdout)
    loop = re.search(r"^\(wall\)\s+([0-9.]+)", p.stdout, re.M)
    return {"wall": wall, "loop": float(loop.group(1)) if loop else float("nan"), "fed": int(fed.group(1)) if fed else 0}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default=str(REPO / "cases" / "belt_sorter" / "demo.toml"))
    ap.add_argument("--end", type=float, default=None, help="simulated time (s; default the case's time.end)")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1], help="MPI ranks / threads (1 2)")
    ap.add_argument("--work", default=str(REPO / "build" / "peers" / "belt_stream"))
    ap.add_argument("--liggghts-only", action="store_true")
    a = ap.parse_args()
    case = resolved_case(a.case)
    end = a.end if a.end is not None else get(case, "time.end")
    m = Machine(case, end)
    work = Path(a.work)
    print("belt stream: %s, %.3g s simulated, feed %.3g g/s over [%.3g, %.3g] s"
          % (a.case, end, m.rate * 1e3, m.t_start, m.t_end))
    print("wall: the whole process (start-up included); loop: the time loop alone (LIGGGHTS's Loop time,")
    print("sortflow's phase table total); s per sim s and the real-time factor from the loop")
    print("%-10s %6s %10s %10s %12s %10s %14s %12s" % ("code", "cores", "wall (s)", "loop (s)", "s per sim s", "fed",
                                                       "step", "real-time x"))
    result = {}
    for ranks in a.ranks:
        lig = run_liggghts(case, m, end, ranks, work / ("liggghts_np%d" % ranks))
        print("%-10s %6d %10.2f %10.2f %12.2f %10d %14s %12.3g" % ("LIGGGHTS", ranks, lig["wall"], lig["loop"],
              lig["loop"] / end, lig["fed"], "dt %.3g" % lig["dt"], end / lig["loop"]))
        result["liggghts_np%d_s" % ranks] = lig["wall"]
        result["liggghts_np%d_loop_s" % ranks] = lig["loop"]
        result["liggghts_np%d_atom_steps_per_s" % ranks] = lig["atom_steps"] / lig["loop"]
        if a.liggghts_only:
            continue
        sf = run_sortflow(Path(a.case).resolve(), end, ranks, work)
        print("%-10s %6d %10.2f %10.2f %12.2f %10d %14s %12.3g" % ("sortflow", ranks, sf["wall"], sf["loop"],
              sf["loop"] / end, sf["fed"], "case time.dt", end / sf["loop"]))
        result["sortflow_t%d_s" % ranks] = sf["wall"]
        result["sortflow_t%d_loop_s" % ranks] = sf["loop"]
        result["ratio_%d" % ranks] = lig["wall"] / sf["wall"]
        result["loop_ratio_%d" % ranks] = lig["loop"] / sf["loop"]
        print("%-10s %6d  LIGGGHTS / sortflow: wall %.2fx, loop %.2fx" % ("ratio", ranks, lig["wall"] / sf["wall"],
                                                                         lig["loop"] / sf["loop"]))
    print("RESULT belt_stream end=%g %s" % (end, " ".join("%s=%.4g" % kv for kv in result.items())))


if __name__ == "__main__":
    main()
