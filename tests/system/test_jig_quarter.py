#!/usr/bin/env python3
"""Long validation (ctest label `long`, not in the default suite): the inverse glass/ceramic
`quarter` jig with C = 600 sorts — the mean density of the upper half of the pile, ρ̄_sup,
starts near the ceramic density and falls towards the glass density within the run.

The inversion of a heavy-on-top bed is an instability whose onset time varies from deposit
to deposit (measured 2026-12-16 with the same code: seeds 2 and 3 end at ρ̄_sup = 2,587 and
2,562 kg/m³, fully inverted; seed 1 had only started to invert after 21 cycles, 3,480), so
one deposit is not a fair judge. The case is run on three deposits (seeds 1, 2, 3) through
`sortflow sweep --seeds 3 --jobs 2`, as a user computes error bars.

Criterion, per deposit: ρ̄_sup(0) > 3400 kg/m³ (the top half is ceramic, 3670), and "sorted"
when the mean ρ̄_sup over the last cycle is below ρ̄_sup(0) − 0.3 (3670 − 2500) =
ρ̄_sup(0) − 351 kg/m³. The test passes when every deposit starts ceramic-topped, at least two
of the three sort, and the median final ρ̄_sup is below 3,000 kg/m³ (more than half-way to
glass).

Usage: test_jig_quarter.py SORTFLOW_EXE SOURCE_DIR
"""
import csv
import pathlib
import statistics
import subprocess
import sys
import tempfile

EXE, SRC = sys.argv[1], pathlib.Path(sys.argv[2])
with tempfile.TemporaryDirectory() as tmp:
    out = pathlib.Path(tmp) / "quarter"
    p = subprocess.run([EXE, "sweep", str(SRC / "cases/jig/quarter.toml"), "--seeds", "3", "--jobs", "2",
                        "--out", str(out), "--set", "boundary.walls.penalty=600",
                        "--set", f"jig.pile_dir={pathlib.Path(tmp) / 'piles'}"], text=True)
    if p.returncode != 0:
        print("sweep failed")
        sys.exit(1)
    rows = list(csv.DictReader(open(out / "summary.csv")))
    starts_ok, sorted_count, finals = True, 0, []
    for r in rows:
        series = list(csv.DictReader(open(out / r["variant"] / "jig_timeseries.csv")))
        t = [float(s["t"]) for s in series]
        rho = [float(s["rho_sup"]) for s in series]
        last = [x for ti, x in zip(t, rho) if ti >= t[-1] - 0.776]
        mean_last = sum(last) / len(last)
        sorted_ = mean_last < rho[0] - 351
        starts_ok = starts_ok and rho[0] > 3400
        sorted_count += sorted_
        finals.append(rho[-1])
        print(f"{r['variant']} (seed {r['case.seed']}): rho_sup(0) = {rho[0]:.1f}, mean over the last cycle = "
              f"{mean_last:.1f} kg/m^3, final {rho[-1]:.1f}: {'sorted' if sorted_ else 'not sorted'}")
    median_final = statistics.median(finals) if finals else float("nan")
    print(f"{sorted_count} of {len(rows)} deposits sorted; median final rho_sup = {median_final:.1f} kg/m^3")
    ok = len(rows) == 3 and starts_ok and sorted_count >= 2 and median_final < 3000
    print("1 passed, 0 failed" if ok else "0 passed, 1 failed")
    sys.exit(0 if ok else 1)
