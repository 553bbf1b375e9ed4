#!/usr/bin/env python3
"""Determinism: the same case and seed give bit-identical results across repeated runs and,
for the serial contact solve, across thread counts; a sweep's per-variant results do not
depend on --jobs (which also changes each variant's thread count).

Compared: every CSV a run writes (columns of wall-clock time excluded by name) and every
dataset of its HDF5 files, exactly (h5py; the files' bytes differ by HDF5's object times).

Usage: test_determinism.py SORTFLOW_EXE SOURCE_DIR
"""
import csv
import pathlib
import subprocess
import sys
import tempfile

EXE, SRC = sys.argv[1], pathlib.Path(sys.argv[2])
failures = []
TIMING = ("wall", "seconds", "_s", "eta")  # column names that measure the machine, not the physics


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, cwd):
    p = subprocess.run([EXE, *args], capture_output=True, text=True, cwd=cwd, timeout=1200)
    if p.returncode != 0:
        print(p.stdout[-2000:], p.stderr[-2000:])
    return p.returncode


def is_timing(column):
    c = column.lower()
    return any(c.endswith(t) or c.startswith(t) for t in TIMING)


def csv_table(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    keep = [i for i, c in enumerate(rows[0]) if not is_timing(c)]
    # key,value tables (metrics.csv): the rows of timing keys out too
    return [[r[i] for i in keep if i < len(r)] for r in rows if not (r and is_timing(r[0]))]


def h5_datasets(path):
    import h5py
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()].tobytes()) if isinstance(obj, h5py.Dataset) else None)
    return out


def same_results(a, b, what):
    """Every CSV and HDF5 file of run folder a equal to b's."""
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.suffix in (".csv", ".h5"))
    check(len(files) > 0, f"{what}: results to compare ({len(files)} files)")
    for rel in files:
        if not (b / rel).exists():
            check(False, f"{what}: {rel} in both runs")
            continue
        if rel.suffix == ".csv":
            ta, tb = csv_table(a / rel), csv_table(b / rel)
            check(ta == tb, f"{what}: {rel} identical ({len(ta) - 1} rows)")
        else:
            da, db = h5_datasets(a / rel), h5_datasets(b / rel)
            check(da.keys() == db.keys() and all(da[k] == db[k] for k in da),
                  f"{what}: {rel} identical ({len(da)} datasets)")


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    # A dry pile (grains runner): twice on one thread, then on two. 6,000 grains, so that the
    # threaded parts (detection, row building: from 2,048 grains) run on both threads.
    pile = SRC / "cases/examples/pile.toml"
    big = ["--set", "fill.beads.count=6000", "--set", "obstacles.box.hi=[0.12,0.2,0.12]",
           "--set", "fill.beads.hi=[0.12,0.2,0.12]", "--set", "time.end=0.03", "--set", "output.interval=0.01"]
    for name, threads in (("pile_a", 1), ("pile_b", 1), ("pile_t2", 2)):
        check(run(["run", str(pile), "--smoke", "--quiet", "--out", str(tmp / name),
                   "--set", f"nscd.threads={threads}", *big], tmp) == 0, f"{name} runs")
    same_results(tmp / "pile_a", tmp / "pile_b", "pile, repeated")
    same_results(tmp / "pile_a", tmp / "pile_t2", "pile, 1 and 2 threads")

    # A coupled case (fluid + grains + drag), repeated.
    sed = SRC / "cases/examples/sedimentation.toml"
    for name in ("sed_a", "sed_b"):
        check(run(["run", str(sed), "--smoke", "--quiet", "--out", str(tmp / name)], tmp) == 0, f"{name} runs")
    same_results(tmp / "sed_a", tmp / "sed_b", "sedimentation, repeated")

    # A jig sweep: --jobs 1 (each variant on every core) against --jobs 2 (one core each).
    demo, piles = SRC / "cases/jig/demo.toml", tmp / "piles"
    for name, jobs in (("sweep_j1", 1), ("sweep_j2", 2)):
        check(run(["sweep", str(demo), "--vary", "boundary.walls.penalty=1,600", "--jobs", str(jobs), "--smoke",
                   "--out", str(tmp / name), "--set", f"jig.pile_dir={piles}"], tmp) == 0, f"{name} runs")
    variants = sorted(p.name for p in (tmp / "sweep_j1").iterdir() if p.is_dir())
    check(len(variants) == 2, f"two variants ({variants})")
    for v in variants:
        same_results(tmp / "sweep_j1" / v, tmp / "sweep_j2" / v, f"sweep variant {v}, --jobs 1 and 2")

print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)
