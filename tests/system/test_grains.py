#!/usr/bin/env python3
"""System tests of the dry grains runner (case.kind = "grains"): smoke runs of the real example
case files, with physical checks on what they write.

pile: cases/examples/pile.toml settles in its box: at the end the grains are at rest
      (v_max < 0.02 m/s), none is below the floor by more than 10 tol, the lowest touch it, and
      the mean contact force on the box carries the pile's weight within 1 %.
belt: cases/examples/belt.toml: the belt carries the beads forward: mean x velocity between
      0.9 x 2/7 of the belt speed (rolling without slip, angular momentum about the contact
      point) and 1.02 x the belt speed, and every bead moved forward.

Usage: test_grains.py SORTFLOW_EXE SOURCE_DIR OUT_DIR pile|belt
"""
import csv
import math
import pathlib
import subprocess
import sys

import h5py
import numpy as np

EXE, SRC, OUT, WHAT = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]), sys.argv[4]
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(case):
    p = subprocess.run([EXE, "run", str(SRC / "cases" / "examples" / case), "--smoke", "--quiet", "--out", str(OUT)],
                       capture_output=True, text=True, timeout=600)
    print(p.stdout[-3000:], p.stderr[-3000:])
    if p.returncode != 0:
        sys.exit("sortflow run failed with code %d" % p.returncode)


def last_row():
    with open(OUT / "grains.csv") as f:
        rows = list(csv.DictReader(f))
    return rows[0], rows[-1]


def snapshots():
    with h5py.File(OUT / "grains.h5", "r") as f:
        names = sorted(k for k in f.keys() if "position" in f[k])
        return [{k: np.array(f[n][k]) for k in f[n].keys()} for n in (names[0], names[-1])]


if WHAT == "pile":
    run("pile.toml")
    first, last = last_row()
    s0, s1 = snapshots()
    x, r = s1["position"], s1["radius"].reshape(-1)
    mass = 2500.0 * 4.0 / 3.0 * math.pi * r**3
    weight = 9.81 * mass.sum()
    bottom = x[:, 1] - r
    check(float(last["v_max"]) < 0.02, "pile at rest: v_max %.3g m/s < 0.02" % float(last["v_max"]))
    check(bottom.min() > -1e-5, "no grain below the floor: min(y - r) = %.3g m" % bottom.min())
    check(bottom.min() < 1e-4, "the lowest grains touch the floor: min(y - r) = %.3g m" % bottom.min())
    check(x[:, 1].max() < s0["position"][:, 1].max(), "the pile is lower than the lattice")
    fy = float(last["box_Fy"])
    check(abs(-fy / weight - 1) < 0.01, "box force carries the weight: -F_y / W = %.5f" % (-fy / weight))
    check(int(last["warnings"]) == 0, "no budget warnings at the end")
    check((OUT / "contacts.csv").exists(), "contact network written")
elif WHAT == "belt":
    run("belt.toml")
    first, last = last_row()
    s0, s1 = snapshots()
    v_belt = 0.3
    vx = float(last["v_mean_x"])
    check(0.9 * 2 / 7 * v_belt < vx < 1.02 * v_belt, "mean x velocity %.4f m/s in (0.9 x 2/7, 1.02) x belt" % vx)
    ids0 = s0["id"].reshape(-1).astype(int)
    ids1 = s1["id"].reshape(-1).astype(int)
    x0 = dict(zip(ids0, s0["position"][:, 0]))
    dx = np.array([x - x0[i] for i, x in zip(ids1, s1["position"][:, 0])])
    check(dx.min() > 0, "every bead moved forward: min dx = %.4f m" % dx.min())
else:
    sys.exit("unknown test " + WHAT)
sys.exit(1 if failures else 0)
