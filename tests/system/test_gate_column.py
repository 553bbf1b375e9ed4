#!/usr/bin/env python3
"""System test: granular column collapse released by lifting a finite gate
(cases/examples/gate_column.toml, the grains runner, a plate obstacle with a translation driver).

Two columns, aspect ratio a = H0/L0 ~ 2 (the case file) and ~ 0.5 (--set: a 6 cm long, lower
fill behind a gate at x = 6 cm), each settled before the gate lifts at t = 0.2 s. Measured:
  H0   the settled column's height at t = 0.2 s (98th percentile of z + r over the beads),
  L0   the gate's position, a = H0 / L0,
  L_f  the deposit's run-out at the end (98th percentile of x + r: a few beads rolling off the
       front are not the deposit),
and the normalised run-out (L_f - L0)/L0 is reported against the laboratory scalings of
granular column collapse in channels: (L_f - L0)/L0 ~ 1.2 a for a < 3 (Lajeunesse, Monnier &
Homsy 2005, rectangular channel) and ~ 1.6 a for a < 2.3 (Lube et al. 2005). These are a
comparison, not a pass mark: our channel is ~4 beads wide with wall friction 0.3 and rolling
resistance 0.1, not the experiments' set-up. Asserted, loosely, with the reasons:
  * the gate opened: its surface in obstacles.h5 has moved up by its travel (0.2 m, to 1e-9 m),
    and the deposit spread beyond it (L_f > L0 + 2 bead diameters);
  * the run-out grows with a (the one robust trend of every study);
  * each normalised run-out within a factor 3 of 1.2 a (any working collapse is; a gate that
    drags the beads up or a deposit that never stops is not);
  * the deposit has stopped: its 98th-percentile front moved < 1 mm over the last 0.05 s.

Usage: test_gate_column.py SORTFLOW_EXE SOURCE_DIR OUT_DIR
"""
import pathlib
import subprocess
import sys

import h5py
import numpy as np

EXE, SRC, OUT = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
CASE = SRC / "cases" / "examples" / "gate_column.toml"
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(out, sets):
    cmd = [EXE, "run", str(CASE), "--quiet", "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    print(p.stdout[-1500:], p.stderr[-1500:])
    if p.returncode != 0:
        sys.exit("sortflow run failed with code %d" % p.returncode)


def frames(out):
    with h5py.File(out / "grains.h5", "r") as f:
        return [(float(i) * 0.05, np.array(f[n]["position"]), np.array(f[n]["radius"]).reshape(-1))
                for i, n in enumerate(sorted(f.keys()))]


def gate_lift(out):
    with h5py.File(out / "obstacles.h5", "r") as f:
        names = sorted(f.keys())
        return float(np.array(f[names[-1]]["position"])[:, 2].min() - np.array(f[names[0]]["position"])[:, 2].min())


def measure(out, L0):
    fr = frames(out)
    release = min(fr, key=lambda s: abs(s[0] - 0.2))
    H0 = np.percentile(release[1][:, 2] + release[2], 98)
    front = [np.percentile(x[:, 0] + r, 98) for _, x, r in fr]
    return H0, front[-1], abs(front[-1] - front[-2])


columns = [("a2", 0.03, []),
           ("a05", 0.06, ["fill.column.hi=[0.06, 0.016, 0.055]", "obstacles.gate.corner=[0.06, 0.0, 0.0]",
                          "obstacles.gate.edge2=[0.0, 0.0, 0.08]"])]
results = []
for name, L0, sets in columns:
    out = OUT / name
    run(out, sets)
    H0, Lf, creep = measure(out, L0)
    a, runout = H0 / L0, (Lf - L0) / L0
    results.append((a, runout))
    print("column %s: L0 %.3f m, H0 %.4f m, a = %.2f, run-out L_f %.4f m, (L_f - L0)/L0 = %.2f; "
          "Lajeunesse 2005 1.2 a = %.2f, Lube 2005 1.6 a = %.2f" % (name, L0, H0, a, Lf, runout, 1.2 * a, 1.6 * a))
    check(abs(gate_lift(out) - 0.2) < 1e-9, "%s: the gate lifted by its travel, 0.2 m" % name)
    check(Lf > L0 + 0.008, "%s: the deposit spread beyond the gate" % name)
    check(runout / (1.2 * a) < 3 and runout / (1.2 * a) > 1 / 3, "%s: run-out within a factor 3 of 1.2 a" % name)
    check(creep < 1e-3, "%s: the deposit has stopped (front moved %.2g m in the last 0.05 s)" % (name, creep))
(a_hi, r_hi), (a_lo, r_lo) = results
check(a_hi > a_lo, "the two columns have different aspect ratios (%.2f, %.2f)" % (a_lo, a_hi))
check(r_hi > r_lo, "the run-out grows with the aspect ratio")
print("RESULT gate_column a_low=%.2f runout_low=%.2f a_high=%.2f runout_high=%.2f" % (a_lo, r_lo, a_hi, r_hi))
sys.exit(1 if failures else 0)
