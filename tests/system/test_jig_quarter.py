#!/usr/bin/env python3
"""Long validation (ctest label `long`, not in the default suite): does the inverse glass/ceramic
`quarter` jig sort, as opposed to merely mix, and do the walls steer it the way docs/CASES.md §1
says? Issue 22 item 6.

Runs, through `sortflow sweep` as a user computes error bars: C = boundary.walls.penalty in
{1, 600, 1e6} (the case file's wall form, the paper's) x three deposits (seeds 1, 2, 3), 21
cycles each, --jobs 2. The thresholds below were written down, with their reasons, before the
test was first run with them.

1. Sorting index. For a deposit, with ρ̄_sup the mean density (Σm/ΣV) of the upper half of the
   pile by count (docs/CASES.md §1.3),
       s(t) = (ρ̄_sup(0) − ρ̄_sup(t)) / (ρ̄_sup(0) − ρ_light-on-top),
   0 for the initial bed, 1 for the ideal inverted one (the upper half as light as the pile
   allows: all light grains if there are at least half as many as grains, the ρ of the light
   material, 2500 kg/m³ here; else all light grains plus the mean heavy grain for the rest).
   A bed that only MIXES tends to the well-mixed upper half, whose density is the mean density
   of the whole pile, ρ_mixed = Σm/ΣV over all grains (about 3,060 kg/m³ for this pile), i.e.
   s_mixed = (ρ̄_sup(0) − ρ_mixed)/(ρ̄_sup(0) − ρ_light-on-top) (about 0.52). Both reference
   densities are computed from each deposit's own pile file.
   s_end = s of the mean ρ̄_sup over the last cycle (one cycle of averaging removes the
   pulsation's in-cycle swing of the upper half).
   Criteria at C = 600 (the case file's value):
   * every deposit starts inverse: ρ̄_sup(0) > ρ_mixed + 0.8 (ρ_heavy − ρ_mixed), the upper
     half at least 80 % of the way from mixed to all heavy (a dry inverse deposit has a few
     light grains pushed above the interface only);
   * a deposit has SORTED when s_end > (1 + s_mixed)/2: beyond the well-mixed state by half of
     what separates it from the ideal inversion. Mixing alone cannot pass it (it stops at
     s_mixed), and half-way is the largest margin that still calls a bed with a residual mixed
     zone sorted. The inversion is an instability whose onset varies between deposits (one of
     three deposits of the earlier form had barely started after 21 cycles), so at least two of
     the three deposits must sort and the median s_end must pass the threshold too.
2. The light grains' layer fraction grows in the top layer. The top layer is the highest layer
   of layers.csv holding at least 5 % of the grains at cycle 0 (the bed's surface zone, not the
   few grains thrown above it). At C = 600, in every deposit, x_L there at the last cycle must
   exceed its cycle-0 value (light grains have reached the surface), and in every deposit that
   sorted (criterion 1) by more than half of what it could gain, x_L(end) > x_L(0) +
   0.5 (1 − x_L(0)): an upper half that went more than half-way to inverted has carried the
   light grains to its top first.
3. Direction of r = ⟨ρ_int/ρ_ext⟩ (r < 1: the light grains gather in the central column; r > 1:
   they rise along the walls; docs/CASES.md §1.3). Strongly held walls (C = 1e6) make the
   fluid stick to them, the heavy grains slide down along the walls and the light grains rise
   through the centre: r < 1. Weakly held walls (C = 1) let the fluid slip up along them and
   the light grains rise there: r > 1. Asserted on the median of the three deposits (the sign
   of r − 1, no margin: the direction is what is claimed, and the median of three discards one
   deposit whose instability started late), and r(C = 1) > r(C = 1e6) for every deposit (the
   same pile, only C differs).

Usage: test_jig_quarter.py SORTFLOW_EXE SOURCE_DIR
"""
import csv
import math
import pathlib
import statistics
import subprocess
import sys
import tempfile
import tomllib

EXE, SRC = sys.argv[1], pathlib.Path(sys.argv[2])
CASE = SRC / "cases/jig/quarter.toml"
PERIOD = 0.776
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def densities():
    case = tomllib.loads(CASE.read_text())
    jig = case["jig"]
    return case["materials"][jig["light"]]["density"], case["materials"][jig["heavy"]]["density"]


def pile_references(pile, rho_l, rho_h):
    """ρ_mixed (the whole pile's Σm/ΣV) and ρ_light-on-top of a pile CSV (species 0 light)."""
    vl, vh = [], []
    for r in rows(pile):
        v = 4.0 / 3.0 * math.pi * float(r["radius"]) ** 3
        (vl if int(r["species"]) == 0 else vh).append(v)
    mixed = (rho_l * sum(vl) + rho_h * sum(vh)) / (sum(vl) + sum(vh))
    half = (len(vl) + len(vh)) // 2
    if len(vl) >= half:
        top = rho_l
    else:
        extra = (half - len(vl)) * statistics.mean(vh)
        top = (rho_l * sum(vl) + rho_h * extra) / (sum(vl) + extra)
    return mixed, top


def top_layer_fractions(layers):
    """x_L of the top layer (highest with >= 5 % of the grains at cycle 0) at cycle 0 and last."""
    cycles = sorted({int(float(r["cycle"])) for r in layers})
    first = [r for r in layers if int(float(r["cycle"])) == cycles[0]]
    last = [r for r in layers if int(float(r["cycle"])) == cycles[-1]]
    n0 = sum(int(float(r["n_L"])) + int(float(r["n_H"])) for r in first)
    held = [r for r in first if int(float(r["n_L"])) + int(float(r["n_H"])) >= 0.05 * n0]
    top = max(held, key=lambda r: float(r["layer_bottom"]))["layer_bottom"]
    x0 = float(next(r for r in first if r["layer_bottom"] == top)["x_L"])
    x1 = float(next(r for r in last if r["layer_bottom"] == top)["x_L"])
    return float(top), x0, x1


def main():
    rho_l, rho_h = densities()
    with tempfile.TemporaryDirectory() as tmp:
        out, piles = pathlib.Path(tmp) / "quarter", pathlib.Path(tmp) / "piles"
        p = subprocess.run([EXE, "sweep", str(CASE), "--vary", "boundary.walls.penalty=1,600,1e6",
                            "--seeds", "3", "--jobs", "2", "--out", str(out),
                            "--set", f"jig.pile_dir={piles}"], text=True)
        if p.returncode != 0:
            print("sweep failed")
            return 1
        summary = rows(out / "summary.csv")
        check(len(summary) == 9 and all(r["status"] == "ok" for r in summary), "9 variants ran")
        by = {}
        for r in summary:
            by[(float(r["boundary.walls.penalty"]), int(r["case.seed"]))] = r
        seeds = sorted({s for _, s in by})
        s_end, thresholds, sorted_seeds = {}, [], []
        for seed in seeds:
            pile = sorted(piles.glob(f"pile_inverse_s{seed}_*.csv"))
            check(len(pile) == 1, f"seed {seed}: one pile file")
            mixed, top = pile_references(pile[0], rho_l, rho_h)
            run = out / by[(600.0, seed)]["variant"]
            series = rows(run / "jig_timeseries.csv")
            t = [float(x["t"]) for x in series]
            rho = [float(x["rho_sup"]) for x in series]
            last = [x for ti, x in zip(t, rho) if ti >= t[-1] - PERIOD]
            rho_end = sum(last) / len(last)
            s_mixed = (rho[0] - mixed) / (rho[0] - top)
            s_end[seed] = (rho[0] - rho_end) / (rho[0] - top)
            threshold = 0.5 * (1.0 + s_mixed)
            thresholds.append(threshold)
            print(f"seed {seed}, C = 600: rho_sup(0) = {rho[0]:.1f}, well mixed {mixed:.1f}, light on top "
                  f"{top:.1f}, last cycle {rho_end:.1f} kg/m^3; s_end = {s_end[seed]:.3f} "
                  f"(mixed {s_mixed:.3f}, threshold {threshold:.3f})")
            check(rho[0] > mixed + 0.8 * (rho_h - mixed), f"seed {seed}: the deposit starts inverse")
            if s_end[seed] > threshold:
                sorted_seeds.append(seed)
            zone, x0, x1 = top_layer_fractions(rows(run / "layers.csv"))
            print(f"seed {seed}, C = 600: top layer from {zone:.3f} m, x_L {x0:.3f} -> {x1:.3f}")
            check(x1 > x0, f"seed {seed}: the light fraction grows in the top layer")
            if seed in sorted_seeds:
                check(x1 > x0 + 0.5 * (1.0 - x0),
                      f"seed {seed}: sorted, the top layer more than half-way to all light")
        check(len(sorted_seeds) >= 2, f"at least two of three deposits sorted ({sorted_seeds})")
        med, med_threshold = statistics.median(s_end.values()), statistics.median(thresholds)
        check(med > med_threshold, f"median s_end {med:.3f} beyond the median threshold {med_threshold:.3f}")
        r1 = {s: float(by[(1.0, s)]["r"]) for s in seeds}
        r6 = {s: float(by[(1e6, s)]["r"]) for s in seeds}
        print("r at C = 1:   " + ", ".join(f"seed {s} {r1[s]:.4f}" for s in seeds))
        print("r at C = 1e6: " + ", ".join(f"seed {s} {r6[s]:.4f}" for s in seeds))
        check(statistics.median(r1.values()) > 1.0, "C = 1: median r > 1 (light grains along the walls)")
        check(statistics.median(r6.values()) < 1.0, "C = 1e6: median r < 1 (light grains in the centre)")
        for s in seeds:
            check(r1[s] > r6[s], f"seed {s}: r(C = 1) > r(C = 1e6)")
    print(f"{'1 passed, 0 failed' if not failures else '0 passed, 1 failed'} ({len(failures)} failed checks)")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
