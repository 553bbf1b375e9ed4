#!/usr/bin/env python3
"""System tests of the jig case: smoke runs of the real case files (demo, quarter, full), a
sweep over C in {1, 600} x 2 seeds with --jobs 2 whose summary rows and plots are checked, and
the jig with rigid clusters (cases/examples/jig_shapes.toml: its pile, cache and metrics), and
the deposition's energy rest criterion.

Usage: test_jig.py SORTFLOW_EXE SOURCE_DIR [smoke|sweep|shapes]
"""
import csv
import math
import os
import pathlib
import subprocess
import sys
import tempfile

EXE, SRC, WHAT = sys.argv[1], pathlib.Path(sys.argv[2]), sys.argv[3]
PY = "/usr/bin/python3" if pathlib.Path("/usr/bin/python3").exists() else sys.executable
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, cwd):
    p = subprocess.run(args, capture_output=True, text=True, cwd=cwd, timeout=1200)
    if p.returncode != 0:
        print(p.stdout[-2000:], p.stderr[-2000:])
    return p


# The five coefficients of the shorthand, each its own value so a swapped pair would show.
FRICTION = {"light_light": 0.3, "light_wall": 0.4, "light_heavy": 0.5, "heavy_heavy": 0.6, "heavy_wall": 0.7}
PAIRS = {"light_light": ("plastic", "plastic"), "light_wall": ("plastic", "wall"),
         "light_heavy": ("plastic", "glass"), "heavy_heavy": ("glass", "glass"), "heavy_wall": ("glass", "wall")}


def contact_tables(mu):
    return "".join(f'\n[contact.{k}]\nlaw = "inelastic_coulomb"\nmaterials = ["{a}", "{b}"]\nmu = {mu[k]}\n'
                   for k, (a, b) in PAIRS.items())


def check_contact_tables(tmp, piles):
    """A jig with [contact.*] tables gives the same answer as the jig.friction shorthand with the
    same values, byte for byte; other values give another answer; both at once are refused."""
    demo = (SRC / "cases/jig/demo.toml").read_text().replace('"../../meshes/', f'"{SRC}/meshes/')
    base = [EXE, "run", "--smoke", "--quiet", "--set", f"jig.pile_dir={piles}"]
    shorthand = [a for k, v in FRICTION.items() for a in ("--set", f"jig.friction.{k}={v}")]
    p = run(base[:2] + [str(SRC / "cases/jig/demo.toml")] + base[2:] + shorthand + ["--out", str(tmp / "short")], tmp)
    check(p.returncode == 0, "demo with the jig.friction shorthand runs")
    tables = tmp / "tables.toml"
    tables.write_text(demo + contact_tables(FRICTION))
    p = run(base[:2] + [str(tables)] + base[2:] + ["--out", str(tmp / "tables")], tmp)
    check(p.returncode == 0, "demo with [contact.*] tables runs")
    for f in ("jig_timeseries.csv", "layers.csv"):
        a, b = tmp / "short" / f, tmp / "tables" / f
        check(a.exists() and b.exists() and a.read_bytes() == b.read_bytes(),
              f"[contact.*] tables and the shorthand give the same {f}")
    other = tmp / "other.toml"
    other.write_text(demo + contact_tables({k: 0.0 for k in FRICTION}))
    p = run(base[:2] + [str(other)] + base[2:] + ["--out", str(tmp / "other")], tmp)
    a, b = tmp / "short" / "jig_timeseries.csv", tmp / "other" / "jig_timeseries.csv"
    check(p.returncode == 0 and b.exists() and a.read_bytes() != b.read_bytes(),
          "frictionless [contact.*] tables give another answer")
    p = run(base[:2] + [str(tables)] + base[2:] + ["--set", "jig.friction.light_wall=0.4", "--out", str(tmp / "x")], tmp)
    check(p.returncode == 2 and "jig.friction.light_wall" in p.stderr and "shorthand" in p.stderr,
          "the shorthand and [contact.*] tables together are refused (exit 2, naming the key)")


CLUSTER_HEADER = "x,y,z,radius,species,shape,qw,qx,qy,qz"


def check_shapes(tmp, piles):
    """The jig with clusters: plastic rods below glass short rods and fragments (70/30)."""
    case = SRC / "cases/examples/jig_shapes.toml"
    base = [EXE, "run", str(case), "--smoke", "--set", f"jig.pile_dir={piles}"]
    out = tmp / "shapes"
    p = run(base + ["--out", str(out)], tmp)
    check(p.returncode == 0, "jig_shapes: smoke run exits 0")
    check("depositing the initial pile" in p.stdout, "jig_shapes: the pile of clusters is deposited")
    # The deposition stops at rest (the default jig.pile_rest = "rms_speed": RMS speed <
    # jig.pile_rest_speed = 5 mm/s) or at its max_time of 4 s: its progress line ends before 4 s
    # only if it came to rest.
    times = [float(l.split("t = ")[1].split()[0]) for l in p.stdout.splitlines() if l.startswith("finished:")]
    check(len(times) == 2 and times[0] < 4.0, f"jig_shapes: the deposit comes to rest before 4 s (t = {times[:1]})")
    for f in ("grains.xdmf", "members.xdmf", "members.h5", "layers.csv", "jig_timeseries.csv", "metrics.csv"):
        check((out / f).exists(), f"jig_shapes: {f} written")
    files = sorted(piles.glob("pile_*.csv"))
    check(len(files) == 1, f"jig_shapes: one pile file ({len(files)})")
    if not files or not (out / "metrics.csv").exists():
        return
    lines = files[0].read_text().splitlines()
    check(lines[0] == CLUSTER_HEADER, f"jig_shapes: the pile has the cluster columns ({lines[0]})")
    rows = list(csv.DictReader(lines))
    kinds = {(r["species"], r["shape"]) for r in rows}
    check(kinds == {("0", "rod"), ("1", "short_rod"), ("1", "fragment")},
          f"jig_shapes: light rods, heavy short rods and fragments ({sorted(kinds)})")
    q_err = max(abs(math.sqrt(sum(float(r[k]) ** 2 for k in ("qw", "qx", "qy", "qz"))) - 1) for r in rows)
    check(q_err < 1e-12, f"jig_shapes: unit orientations in the pile (|q| - 1 <= {q_err:.1e})")
    heavy = [r for r in rows if r["species"] == "1"]
    frac = sum(r["shape"] == "short_rod" for r in heavy) / max(1, len(heavy))
    # 180 heavy grains drawn with p = 0.7: binomial sd 0.034, so 4 sd is 0.14
    check(abs(frac - 0.7) < 0.14, f"jig_shapes: short rods {frac:.3f} of the heavy grains (0.7 asked)")
    # Deposited: centres inside the tank, a bed of 300 grains of V ~ 4.5e-7 m^3 on 0.01 m^2 at a
    # packing >= 0.35 is < 4 cm deep, + a rod's half length: every centre below 6 cm.
    y = [float(r["y"]) for r in rows]
    inside = all(0 < float(r["x"]) < 0.1 and 0 < float(r["z"]) < 0.1 for r in rows) and min(y) > 0
    check(inside and max(y) < 0.06, f"jig_shapes: the pile lies in the tank (top centre {max(y):.4f} m)")
    m = dict(l.strip().split(",", 1) for l in (out / "metrics.csv").read_text().splitlines()[1:])
    check(int(float(m["grains"])) == len(rows), f"jig_shapes: every pile grain in the run ({m['grains']})")
    rho = float(m["rho_sup_final"])
    # a mass-weighted mean of 1410 and 2500 kg/m^3 whatever the volumes
    check(1410 <= rho <= 2500, f"jig_shapes: rho_sup between the two densities ({rho})")
    r_ = float(m["r"])
    check(math.isfinite(r_) and 0.3 < r_ < 3, f"jig_shapes: r = {r_} finite")
    first = [r for r in csv.DictReader(open(out / "layers.csv")) if r["cycle"] == "0"]
    n_l = sum(int(float(r["n_L"])) for r in first)
    n_h = sum(int(float(r["n_H"])) for r in first)
    check((n_l, n_h) == (len(rows) - len(heavy), len(heavy)),
          f"jig_shapes: the layers count every grain centre (n_L {n_l}, n_H {n_h})")
    # The cached pile: read back (no deposition), the same run to every byte.
    again = tmp / "shapes_again"
    p = run(base + ["--quiet", "--out", str(again)], tmp)
    check(p.returncode == 0 and "depositing" not in p.stdout, "jig_shapes: the second run reads the cached pile")
    a, b = out / "jig_timeseries.csv", again / "jig_timeseries.csv"
    check(b.exists() and a.read_bytes() == b.read_bytes(), "jig_shapes: the cached pile gives the same run")
    # The demo is the same jig with spheres: its pile must be another file, of five columns.
    p = run([EXE, "run", str(SRC / "cases/jig/demo.toml"), "--smoke", "--quiet", "--set", f"jig.pile_dir={piles}",
             "--out", str(tmp / "spheres")], tmp)
    files = sorted(piles.glob("pile_*.csv"))
    heads = sorted(f.read_text().splitlines()[0] for f in files)
    check(p.returncode == 0 and heads == sorted([CLUSTER_HEADER, "x,y,z,radius,species"]),
          "jig_shapes: the sphere demo deposits its own pile (never the clusters')")


def check_energy_rest(tmp, piles):
    """The energy rest criterion through the case keys (the demo's thin smoke bed, held overlaps):
    the deposition says it is at rest, and its deposition.csv shows the kinetic energy per grain
    below the threshold over the last jig.pile_rest_time before the 4-s safety stop."""
    out = tmp / "demo_energy"
    keys = {"jig.pile_rest": "energy", "jig.pile_overlap_correction": "position", "jig.pile_slop": "0.5",
            "jig.pile_requeue": "0.2", "jig.pile_rest_time": "0.1"}
    sets = [a for k, v in keys.items() for a in ("--set", f"{k}={v}")]
    p = run([EXE, "run", str(SRC / "cases/jig/demo.toml"), "--smoke", "--quiet", "--out", str(out),
             "--set", f"jig.pile_dir={piles}", *sets], tmp)
    check(p.returncode == 0, "demo, energy rest criterion: smoke run exits 0")
    check("at rest" in p.stdout and "NOT at rest" not in p.stdout and "warning" not in p.stderr,
          "demo, energy rest criterion: the deposition reports it is at rest, no warning")
    f = out / "deposition.csv"
    check(f.exists(), "demo, energy rest criterion: deposition.csv written")
    if not f.exists():
        return
    rows = list(csv.DictReader(open(f)))
    last = rows[-1]
    check(last["at_rest"] == "1" and float(last["t"]) < 4.0 - 0.5,
          f"demo, energy rest criterion: at rest well before the 4-s stop (t = {last['t']} s)")
    # 0.1 s of 2-ms steps: the last 50 rows all below the threshold
    hold = rows[-50:]
    check(len(rows) > 50 and all(float(r["ke_per_grain"]) < float(r["ke_rest"]) for r in hold),
          "demo, energy rest criterion: kinetic energy per grain below the threshold over the last 0.1 s")


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    piles = tmp / "piles"
    if WHAT == "shapes":
        check_shapes(tmp, piles)
    elif WHAT == "smoke":
        # A "measured" profile shaped like the initial inverse bed: light grains at the bottom.
        measured = tmp / "measured.csv"
        measured.write_text("height,x_L\n0.005,1.0\n0.015,0.9\n0.025,0.6\n0.035,0.1\n0.045,0.0\n")
        for name in ("demo", "quarter", "full"):
            out = tmp / name
            extra = ["--set", f"jig.measured_profile={measured}"] if name == "demo" else []
            p = run([EXE, "run", str(SRC / f"cases/jig/{name}.toml"), "--smoke", "--out", str(out),
                     "--set", f"jig.pile_dir={piles}", *extra], tmp)
            check(p.returncode == 0, f"{name}: smoke run exits 0")
            for f in ("case.resolved.toml", "fluid.xdmf", "grains.xdmf", "layers.csv", "jig_timeseries.csv",
                      "speed_map.csv", "metrics.csv"):
                check((out / f).exists(), f"{name}: {f} written")
            if (out / "metrics.csv").exists():
                m = dict(l.strip().split(",", 1) for l in (out / "metrics.csv").read_text().splitlines()[1:])
                check(0 < int(float(m["grains"])) <= 400, f"{name}: a thin smoke bed ({m['grains']} grains)")
                rho = float(m["rho_sup_final"])
                check(1000 < rho < 4000, f"{name}: rho_sup within the material densities ({rho})")
                if name == "demo":
                    pr = float(m["pearson"])
                    check(pr > 0.5, f"demo: Pearson correlation with a bottom-light profile is high ({pr})")
        p = run([PY, str(SRC / "post/plot_jig.py"), str(tmp / "demo")], tmp)
        check(p.returncode == 0 and (tmp / "demo/composition.png").exists(), "plot_jig.py makes composition.png")
        p = run([EXE, "post", str(tmp / "demo"), "--cycles", "0"], tmp)
        check(p.returncode == 0, "sortflow post on a jig folder runs the jig's plots with --cycles")
        check_contact_tables(tmp, piles)
        check_energy_rest(tmp, piles)
    else:
        out = tmp / "sweep"
        p = run([EXE, "sweep", str(SRC / "cases/jig/demo.toml"), "--vary", "boundary.walls.penalty=1,600",
                 "--seeds", "2", "--jobs", "2", "--smoke", "--out", str(out), "--set", f"jig.pile_dir={piles}"], tmp)
        check(p.returncode == 0, "sweep exits 0")
        rows = list(csv.DictReader(open(out / "summary.csv"))) if (out / "summary.csv").exists() else []
        check(len(rows) == 4, f"summary has 4 rows (got {len(rows)})")
        check(sorted((r["boundary.walls.penalty"], r["case.seed"]) for r in rows)
              == [("1", "1"), ("1", "2"), ("600", "1"), ("600", "2")], "one row per (C, seed)")
        for r in rows:
            check(r["status"] == "ok", f"{r['variant']}: status ok")
            check(math.isfinite(float(r["r"])) and 0.3 < float(r["r"]) < 3, f"{r['variant']}: r = {r['r']} finite")
            check(float(r["wall_s"]) > 0, f"{r['variant']}: wall time recorded")
        # Two variants at a time share the cores: each runs its grains on cores / 2 threads.
        want = max(1, (os.cpu_count() or 1) // 2)
        logs = [(out / r["variant"] / "run.log").read_text() for r in rows]
        check(all(f"{want} grain thread(s)" in t for t in logs), f"each variant on {want} grain thread(s)")
        # The same pile for both C values of one seed.
        check(len(list(piles.glob("pile_*.csv"))) == 2, "two deposits (one per seed), shared by the C values")
        # Re-running skips the finished variants.
        p = run([EXE, "sweep", str(SRC / "cases/jig/demo.toml"), "--vary", "boundary.walls.penalty=1,600",
                 "--seeds", "2", "--jobs", "2", "--smoke", "--out", str(out), "--set", f"jig.pile_dir={piles}"], tmp)
        check(p.returncode == 0 and p.stdout.count("already done, skipped") == 4, "re-run skips finished variants")
        p = run([PY, str(SRC / "post/plot_sweep.py"), str(out)], tmp)
        check(p.returncode == 0 and (out / "r_vs_penalty.png").exists(), "plot_sweep.py makes r_vs_penalty.png")

print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)
