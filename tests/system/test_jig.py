#!/usr/bin/env python3
"""System tests of the jig case: smoke runs of the real case files (demo, quarter, full) and a
sweep over C in {1, 600} x 2 seeds with --jobs 2 whose summary rows and plots are checked.

Usage: test_jig.py SORTFLOW_EXE SOURCE_DIR [smoke|sweep]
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


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    piles = tmp / "piles"
    if WHAT == "smoke":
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
