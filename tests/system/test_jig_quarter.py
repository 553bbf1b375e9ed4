#!/usr/bin/env python3
"""Long validation (ctest label `long`, not in the default suite): the inverse glass/ceramic
`quarter` jig with C = 600 sorts — the mean density of the upper half of the pile, ρ̄_sup,
starts near the ceramic density and falls towards the glass density within the run.

Criterion: ρ̄_sup(0) > 3400 kg/m³ (the top half is ceramic, 3670) and the mean ρ̄_sup over the
last cycle is below ρ̄_sup(0) − 0.3 (3670 − 2500) = ρ̄_sup(0) − 351 kg/m³.

Usage: test_jig_quarter.py SORTFLOW_EXE SOURCE_DIR
"""
import csv
import pathlib
import subprocess
import sys
import tempfile

EXE, SRC = sys.argv[1], pathlib.Path(sys.argv[2])
with tempfile.TemporaryDirectory() as tmp:
    out = pathlib.Path(tmp) / "quarter"
    p = subprocess.run([EXE, "run", str(SRC / "cases/jig/quarter.toml"), "--out", str(out),
                        "--set", "boundary.walls.penalty=600"], text=True)
    if p.returncode != 0:
        print("run failed")
        sys.exit(1)
    rows = list(csv.DictReader(open(out / "jig_timeseries.csv")))
    t = [float(r["t"]) for r in rows]
    rho = [float(r["rho_sup"]) for r in rows]
    last = [r for ti, r in zip(t, rho) if ti >= t[-1] - 0.776]
    mean_last = sum(last) / len(last)
    print(f"rho_sup(0) = {rho[0]:.1f}, mean over the last cycle = {mean_last:.1f} kg/m^3")
    ok = rho[0] > 3400 and mean_last < rho[0] - 351
    print("1 passed, 0 failed" if ok else "0 passed, 1 failed")
    sys.exit(0 if ok else 1)
