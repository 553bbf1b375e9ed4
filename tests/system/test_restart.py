#!/usr/bin/env python3
"""Checkpoints and restarts (docs/RESTART.md): a run restarted from a checkpoint in its middle
continues exactly as the uninterrupted run.

For a runner (grains, shapes, coupled, fluid, k_epsilon: a fluid with the k-epsilon closure, jig): run a case with [checkpoint] every_steps = E
(run A); copy A's folder to B and restart B from a checkpoint in the middle: its outputs are cut
back to the checkpoint's records and continued. Every CSV must then equal A's byte for byte
(metrics.csv without its wall time), every HDF5 dataset bit for bit (the same groups, names,
shapes, values), the XDMF files character for character. The comparison is exact, not within a
tolerance: the same build on the same machine and thread count repeats every floating-point
operation, so any difference is a state the checkpoint missed.

extended: a run to a shorter time.end restarted from its last checkpoint to the full time.end
equals the full run, every output included (the grains runner's obstacles.h5/.xdmf of a lifted
gate, the sorter's files after the last step's extra output).

belt_sorter, belt_sorter_vibrating: the sorter's demo (mass-flow feed and valve bar, restarted
while it feeds; again with the physical ejection on a coarse nozzle field) and its
vibrating-feeder demo (restarted while the container is lifted off the plate), every output
compared as above; the sorter also refuses a restart with a physics key changed or a
time.end before the checkpoint (exit 2 naming the key, its files untouched).

Also (WHAT = refuse): a restart with a physics key changed, a torn checkpoint and a missing one
are refused with exit 2 naming the key or file; a restart may extend the run (time.end).

kill: a short jig (its own small pile, deposited once into a temporary pile_dir) is killed with
SIGKILL at random moments of its time loop (seeded) while it writes checkpoints every 7 steps; after each kill
its HDF5 outputs open with h5py and every step the XDMF lists has its datasets, no CSV has a
torn line, and `--restart` continues it; the final outputs equal the uninterrupted run's.
Half of the kills are timed inside an HDF5 output write: with SORTFLOW_TEST_OUTPUT_PAUSE_MS the
writers pause between their HDF5 calls (core/step_files.cpp), and the kill falls at a random
moment after a temporary HDF5 file has appeared (a step being written, or the consolidation).

sweep: a sweep of two variants, one killed while it runs, is run again (see check_sweep).

Usage: test_restart.py SORTFLOW_EXE SOURCE_DIR
         grains|shapes|coupled|fluid|k_epsilon|jig|belt_sorter|belt_sorter_vibrating|refuse|kill|sweep
"""
import os
import pathlib
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

EXE, SRC, WHAT = sys.argv[1], pathlib.Path(sys.argv[2]), sys.argv[3]
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def run(args, cwd, timeout=1200):
    p = subprocess.run([EXE, "run", *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    if p.returncode != 0:
        print(p.stdout[-2000:], p.stderr[-2000:])
    return p


def h5_datasets(path):
    """{dataset path: array} of an HDF5 file."""
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, np.array(obj)) if isinstance(obj, h5py.Dataset) else None)
    return out


def same_outputs(a, b, label):
    """Every output of run folder a equals b's (CSV bytes, HDF5 datasets bitwise, XDMF text)."""
    names = sorted(p.name for p in a.iterdir() if p.suffix in (".csv", ".h5", ".xdmf"))
    check(names == sorted(p.name for p in b.iterdir() if p.suffix in (".csv", ".h5", ".xdmf")),
          f"{label}: the same output files ({', '.join(names)})")
    for n in names:
        fa, fb = a / n, b / n
        if not fb.exists():
            continue
        if n == "metrics.csv":  # its run_wall_s differs
            ta = [l for l in fa.read_text().splitlines() if not l.startswith("run_wall_s")]
            tb = [l for l in fb.read_text().splitlines() if not l.startswith("run_wall_s")]
            check(ta == tb, f"{label}: {n} equal (but the wall time)")
        elif n == "solver.csv":  # its assembly_s and solve_s columns are timings
            ta, tb = ([l.split(",")[:-2] for l in f.read_text().splitlines()] for f in (fa, fb))
            check(ta == tb, f"{label}: {n} equal (but the timing columns)")
        elif n.endswith(".h5"):
            da, db = h5_datasets(fa), h5_datasets(fb)
            equal = sorted(da) == sorted(db) and all(
                da[k].dtype == db[k].dtype and da[k].shape == db[k].shape and da[k].tobytes() == db[k].tobytes()
                for k in da)
            check(equal, f"{label}: {n}: {len(da)} datasets bitwise equal")
        else:
            check(fa.read_bytes() == fb.read_bytes(), f"{label}: {n} byte for byte equal")


def checkpoints(folder):
    return sorted((folder / "checkpoints").glob("step_*.ckpt"))


def restart_matches(case, args, label, tmp):
    """Run A with checkpoints; B = a copy of A restarted from its middle checkpoint."""
    a, b = tmp / f"{label}_a", tmp / f"{label}_b"
    p = run([str(case), "--quiet", "--out", str(a), *args], tmp)
    check(p.returncode == 0, f"{label}: the uninterrupted run exits 0")
    cks = checkpoints(a)
    check(len(cks) >= 3, f"{label}: {len(cks)} checkpoints kept")
    if p.returncode != 0 or len(cks) < 3:
        return
    shutil.copytree(a, b)
    middle = b / "checkpoints" / cks[len(cks) // 2 - 1].name
    p = run([str(case), "--quiet", "--out", str(b), "--restart", str(middle), *args], tmp)
    check(p.returncode == 0, f"{label}: the restart from {middle.name} exits 0")
    same_outputs(a, b, f"{label} restarted from {middle.name}")


def extension_matches(case, args, short_end, label, tmp):
    """Run A to time.end; run B to short_end with checkpoints, then restart B to time.end from its
    newest checkpoint (its last step): B's outputs must equal A's. A forgotten file shows as one
    that stops at short_end."""
    a, b = tmp / f"{label}_full", tmp / f"{label}_extended"
    p = run([str(case), "--quiet", "--out", str(a), *args], tmp)
    check(p.returncode == 0, f"{label}: the full run exits 0")
    p = run([str(case), "--quiet", "--out", str(b), *args, "--set", f"time.end={short_end}"], tmp)
    check(p.returncode == 0 and bool(checkpoints(b)), f"{label}: the run to time.end = {short_end} exits 0")
    if not checkpoints(b):
        return
    last = checkpoints(b)[-1].name
    p = run([str(case), "--quiet", "--out", str(b), *args, "--restart"], tmp)
    check(p.returncode == 0, f"{label}: its restart from {last} to the full time.end exits 0")
    same_outputs(a, b, f"{label} extended from time.end = {short_end}")


def outputs_bytes(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.suffix in (".csv", ".h5", ".xdmf")}


def check_sorter_refusals(case, args, folder, tmp):
    """A restart of the sorter with a physics key changed, or ending before its checkpoint: exit 2
    naming the key, before any output file is touched."""
    before = outputs_bytes(folder)
    for key, value in (("belt.speed", "1.25"), ("feed.rate", "10.0"), ("time.end", "0.5")):
        p = run([str(case), "--quiet", "--out", str(folder), *args, "--set", f"{key}={value}", "--restart"], tmp)
        check(p.returncode == 2 and key in p.stderr, f"belt_sorter: a restart with {key} = {value}: exit 2 naming it")
    check(outputs_bytes(folder) == before, "belt_sorter: the refused restarts left every output file as it was")


def example(name):
    return SRC / "cases" / "examples" / name


def keep_all(every):
    return ["--set", f"checkpoint.every_steps={every}", "--set", "checkpoint.keep=1000"]


def check_refusals(tmp):
    case = example("pile.toml")  # dt = 2 ms
    pace = ["--quiet", "--smoke", "--set", "output.interval=0.01", *keep_all(10)]
    a = tmp / "refuse"
    p = run([str(case), *pace, "--set", "time.end=0.1", "--out", str(a)], tmp)
    check(p.returncode == 0 and len(checkpoints(a)) == 5, "pile, 50 steps: 5 checkpoints")
    p = run([str(case), *pace, "--out", str(tmp / "none"), "--restart"], tmp)
    check(p.returncode == 2 and "no checkpoint" in p.stderr, "--restart without checkpoints: exit 2, says so")
    p = run([str(case), *pace, "--set", "time.end=0.1", "--out", str(a), "--restart", "--set", "contact.beads.mu=0.4"],
            tmp)
    check(p.returncode == 2 and "contact.beads.mu" in p.stderr, "a physics key changed: exit 2 naming it")
    p = run([str(case), *pace[2:], "--quiet", "--set", "time.end=0.1", "--out", str(a), "--restart"], tmp)
    check(p.returncode == 2 and "--smoke" in p.stderr, "a --smoke checkpoint restarted without --smoke: exit 2")
    torn = tmp / "torn.ckpt"
    data = checkpoints(a)[-1].read_bytes()
    torn.write_bytes(data[: len(data) // 2])
    p = run([str(case), *pace, "--set", "time.end=0.1", "--out", str(a), "--restart", str(torn)], tmp)
    check(p.returncode == 2 and "torn.ckpt" in p.stderr, "a torn checkpoint: exit 2 naming the file")
    # Extending: the 50-step run continued to 80 steps equals an 80-step run.
    p = run([str(case), *pace, "--set", "time.end=0.16", "--out", str(a), "--restart"], tmp)
    check(p.returncode == 0, "a restart to a later time.end exits 0")
    p = run([str(case), *pace, "--set", "time.end=0.16", "--out", str(tmp / "long")], tmp)
    check(p.returncode == 0, "the 80-step run exits 0")
    same_outputs(tmp / "long", a, "pile extended from 50 to 80 steps")


def torn_lines(folder):
    bad = []
    for f in folder.glob("*.csv"):
        text = f.read_text()
        lines = text.splitlines()
        n = len(lines[0].split(",")) if lines else 0
        if text and not text.endswith("\n"):
            bad.append(f"{f.name}: no final newline")
        bad += [f"{f.name}:{i + 2}" for i, l in enumerate(lines[1:]) if len(l.split(",")) != n]
    return bad


def readable(folder):
    """Every step listed in the XDMF files opens with h5py, with the datasets it names."""
    problems = []
    for x in folder.glob("*.xdmf"):
        items = re.findall(r">([\w./]+\.h5):/([\w/]+)</DataItem>", x.read_text())
        try:
            files = {}
            for h5, path in items:
                files.setdefault(h5, h5py.File(folder / h5, "r"))
                np.array(files[h5][path])
            for f in files.values():
                f.close()
        except Exception as e:  # noqa: BLE001 - any failure to read is the finding
            problems.append(f"{x.name}: {e}")
    return problems


def check_kill(tmp):
    demo = SRC / "cases" / "jig" / "demo.toml"
    small = ["--set", "jig.mass_light=0.05", "--set", "jig.mass_heavy=0.09", "--set", "jig.cycles=1.0",
             "--set", f"jig.pile_dir={tmp / 'piles'}", "--set", "output.interval=0.02",
             "--set", "checkpoint.every_steps=7", "--set", "checkpoint.keep=2"]
    ref = tmp / "jig_ref"
    p = run([str(demo), "--quiet", "--out", str(ref), *small], tmp)  # deposits the small pile once
    check(p.returncode == 0, "the uninterrupted short jig exits 0")
    if p.returncode != 0:
        return
    out = tmp / "jig_killed"
    series = out / "jig_timeseries.csv"
    rng = random.Random(21)
    kills, steps, in_write = 0, [], 0
    pause_ms = 40  # per pause; a step's file is written in three pauses

    def rows():
        return series.read_text().count("\n") if series.exists() else 0

    def writing():  # a temporary HDF5 file: a step being written or the series consolidated
        return any(out.glob("*.h5.tmp")) or any(out.glob("*.steps/*.h5.tmp"))

    per_sample = None  # wall time of one row of the time series (10 steps), measured once
    for attempt in range(16):
        # Each kill falls in the time loop: once the run has got one row of the time series
        # (every jig.sample_every = 10 steps) beyond where the last kill left it, at a random
        # moment within about 15 steps, or (odd attempts) within one of the next two output
        # writes, at a random moment of its three pauses.
        mid_write = attempt % 2 == 1
        restart = bool(checkpoints(out))
        if not restart:  # no checkpoint yet: a new run (its files must not be taken for the old ones)
            shutil.rmtree(out, ignore_errors=True)
        base = max(rows(), 2)  # the header and the t = 0 row, or where the killed run had got to
        args = [EXE, "run", str(demo), "--quiet", "--out", str(out), *small] + (["--restart"] if restart else [])
        env = dict(os.environ, SORTFLOW_TEST_OUTPUT_PAUSE_MS=str(pause_ms)) if mid_write else None
        proc = subprocess.Popen(args, cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        t0 = time.time()
        while proc.poll() is None and rows() <= base and time.time() - t0 < 300:
            time.sleep(0.01)
        loop_start = time.time()
        if mid_write:
            for _ in range(rng.randint(0, 1)):  # not always the first write
                while proc.poll() is None and not writing() and time.time() - loop_start < 300:
                    time.sleep(0.002)
                while proc.poll() is None and writing() and time.time() - loop_start < 300:
                    time.sleep(0.002)
            while proc.poll() is None and not writing() and time.time() - loop_start < 300:
                time.sleep(0.002)
            time.sleep(rng.uniform(0.0, 3.2) * pause_ms / 1000)
        else:
            if per_sample is None:
                while proc.poll() is None and rows() <= base + 1 and time.time() - loop_start < 300:
                    time.sleep(0.01)
                per_sample = time.time() - loop_start
            time.sleep(rng.uniform(0.0, 1.5) * per_sample)
        if proc.poll() is not None:
            break
        caught = writing()
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        kills += 1
        in_write += caught
        check(not torn_lines(out), f"kill {kills}: no torn CSV line {torn_lines(out)}")
        probs = readable(out)
        check(not probs, f"kill {kills}: every step the XDMF lists reads with h5py {probs}")
        steps.append(checkpoints(out)[-1].name if checkpoints(out) else "none")
    if proc.poll() is None:
        proc.wait()
    check(kills >= 16, f"killed {kills} times, {in_write} of them with a temporary HDF5 file being written "
          f"(newest checkpoint after each kill: {', '.join(steps)})")
    check(in_write >= 4, f"{in_write} kills fell inside an HDF5 write")
    check(len(set(steps) - {"none"}) >= 2, "the kills fell at two or more stages of the time loop")
    if proc.returncode != 0:
        # The last run is killed in the consolidation of its step files at the end (a temporary
        # <series>.h5.tmp is there), then restarted from its last checkpoint to finish it.
        args = [EXE, "run", str(demo), "--quiet", "--out", str(out), *small, "--restart"]
        proc = subprocess.Popen(args, cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                env=dict(os.environ, SORTFLOW_TEST_OUTPUT_PAUSE_MS=str(pause_ms)))
        t0 = time.time()
        while proc.poll() is None and not any(out.glob("*.h5.tmp")) and time.time() - t0 < 600:
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 3.0) * pause_ms / 1000)
        caught = proc.poll() is None and (any(out.glob("*.h5.tmp")) or any(out.glob("*.steps")))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        check(caught and proc.returncode == -signal.SIGKILL, "the last run killed while it consolidates its outputs")
        probs = readable(out)
        check(not probs and not torn_lines(out), f"then every step the XDMF lists reads with h5py {probs}")
        p = run([str(demo), "--quiet", "--out", str(out), *small, "--restart"], tmp)
        check(p.returncode == 0, "the last run (a restart) runs to the end")
    same_outputs(ref, out, f"jig killed {kills} times and restarted")


def check_sweep(tmp):
    """A sweep whose variant is killed reports it; run again, it resumes that variant from its
    checkpoint and skips the finished one; the resumed variant equals an uninterrupted run."""
    case = example("pile.toml")
    sweep = [EXE, "sweep", str(case), "--vary", "contact.beads.mu=0.4,0.5", "--jobs", "2", "--smoke",
             "--set", "checkpoint.every_steps=20", "--set", "checkpoint.keep=2"]
    out = tmp / "sweep"
    proc = subprocess.Popen([*sweep, "--out", str(out)], cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    victim = None
    for _ in range(600):  # until the first variant has a checkpoint: kill that variant's run
        time.sleep(0.05)
        dirs = sorted(d for d in out.glob("*") if d.is_dir() and checkpoints(d)) if out.exists() else []
        if dirs:
            victim = dirs[0]
            break
    children = subprocess.run(["ps", "-o", "pid=,args=", "--ppid", str(proc.pid)], capture_output=True,
                              text=True).stdout.splitlines()
    pids = [int(l.split()[0]) for l in children if victim is not None and str(victim) in l]
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    log = proc.communicate(timeout=600)[0]
    print(log)
    check(victim is not None and len(pids) == 1, f"a running variant killed ({victim.name if victim else None})")
    if victim is None or len(pids) != 1:
        return
    status = (victim / "status.toml").read_text() if (victim / "status.toml").exists() else ""
    check(proc.returncode != 0 and "KILLED" in log and 'status = "killed"' in status,
          "the sweep reports the variant killed (output, status.toml) and exits non-zero")
    p = subprocess.run([*sweep, "--out", str(out)], cwd=tmp, capture_output=True, text=True, timeout=600)
    print(p.stdout)
    check(p.returncode == 0 and p.stdout.count("already done, skipped") == 1 and
          f"{victim.name}: killed before, resuming from" in p.stdout,
          "re-run: the finished variant skipped, the killed one resumed from its checkpoint")
    ref = tmp / "sweep_ref"
    p = subprocess.run([*sweep, "--out", str(ref)], cwd=tmp, capture_output=True, text=True, timeout=600)
    check(p.returncode == 0, "an uninterrupted sweep exits 0")
    same_outputs(ref / victim.name, victim, f"sweep variant {victim.name} killed and resumed")


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    if WHAT == "grains":  # spheres, position overlap correction (the grains runner's default)
        restart_matches(example("pile.toml"), ["--smoke", *keep_all(50)], "pile", tmp)
        # a gate plate lifted by its driver from t = 0.2 s: obstacles.h5/.xdmf must continue
        gate = ["--smoke", "--set", "output.interval=0.01", *keep_all(50)]
        restart_matches(example("gate_column.toml"), gate, "gate_column", tmp)
        extension_matches(example("gate_column.toml"), gate, 0.12, "gate_column", tmp)
    elif WHAT == "shapes":  # rigid clusters: the general path
        restart_matches(example("shapes_belt.toml"), ["--smoke", *keep_all(50)], "shapes_belt", tmp)
    elif WHAT == "coupled":
        restart_matches(example("fluidised_bed.toml"), ["--smoke", "--set", "output.interval=0.004", *keep_all(1)],
                        "fluidised_bed", tmp)
    elif WHAT == "fluid":
        restart_matches(example("channel2d.toml"), ["--smoke", *keep_all(2)], "channel2d", tmp)
    elif WHAT == "k_epsilon":  # the steady k-epsilon jet: k, eps, nu_T, the growing pseudo-time step
        restart_matches(example("nozzle_jet.toml"), ["--smoke", "--set", "output.interval=1e-9", *keep_all(1)],
                        "nozzle_jet", tmp)
    elif WHAT == "jig":
        restart_matches(SRC / "cases" / "jig" / "demo.toml",
                        ["--smoke", "--set", f"jig.pile_dir={tmp / 'piles'}", "--set", "output.interval=0.01",
                         *keep_all(4)], "jig_demo", tmp)
        restart_matches(example("jig_shapes.toml"),  # rigid clusters in the jig: the members' porosity
                        ["--smoke", "--set", f"jig.pile_dir={tmp / 'piles'}", "--set", "output.interval=0.01",
                         *keep_all(4)], "jig_shapes", tmp)
    elif WHAT == "belt_sorter":  # the demo in full: feed to 3 s, restarted at 2 s while it feeds
        demo = SRC / "cases" / "belt_sorter" / "demo.toml"
        # with the demo's valve bar: the sorting stage's detections continue across the restart,
        # so sorting.csv, sorting_classes.csv, particles.csv and valves.csv equal the full run's
        sorter = keep_all(500)
        restart_matches(demo, sorter, "sorter_demo", tmp)
        # 2.0103 s: 2010 steps, its last step not an output time (the run's extra last output)
        extension_matches(demo, sorter, 2.0103, "sorter_demo", tmp)
        check_sorter_refusals(demo, sorter, tmp / "sorter_demo_b", tmp)
        # the physical ejection (the coarse nozzle field of test_belt_sorter.py's physical test): the
        # jets switched from the live valve timeline, which the restart continues
        p = run([str(example("nozzle_jet.toml")), "--quiet", "--out", str(tmp / "jet"), "--set", "mesh.parameters.h=0.2",
                 "--set", "mesh.parameters.far=10", "--set", "time.pseudo_growth=1.2", "--set", "time.dt_max=1e-3",
                 "--set", "time.end=0.02"], tmp)
        field = tmp / "jet" / "jet_field.h5"
        check(p.returncode == 0 and field.exists(), "sorter_physical: the coarse nozzle field exported")
        if field.exists():
            restart_matches(demo, [*sorter, "--set", "ejection.kind=physical", "--set", f"ejection.field={field}",
                                   "--set", "ejection.nozzle_z=0.03", "--set", "ejection.axis=[0.0, 0.0, -1.0]"],
                            "sorter_physical", tmp)
    elif WHAT == "belt_sorter_vibrating":  # the batch settles, the container lifts from 0.2 s
        restart_matches(SRC / "cases" / "belt_sorter" / "demo_vibrating.toml", keep_all(250), "sorter_vibrating",
                        tmp)
    elif WHAT == "refuse":
        check_refusals(tmp)
    elif WHAT == "kill":
        check_kill(tmp)
    elif WHAT == "sweep":
        check_sweep(tmp)
    else:
        sys.exit("unknown test " + WHAT)

print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)
