#!/usr/bin/env python3
"""System tests of the `sortflow` command line: exit codes, one clear message per bad input
(key, value, file:line), nothing written on bad input, a real fluid smoke run whose HDF5 is
read back with h5py and checked against its XDMF.

Usage: test_cli.py SORTFLOW_EXE SOURCE_DIR
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

EXE, SRC = sys.argv[1], pathlib.Path(sys.argv[2])
BASE = (SRC / "cases/examples/box3d.toml").read_text()
failures = []


def run(*args, cwd=None):
    p = subprocess.run([EXE, *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    return p.returncode, p.stdout, p.stderr


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def case_with(tmp, name, text):
    p = pathlib.Path(tmp) / name
    # the example's mesh path is relative to cases/examples
    p.write_text(text.replace('"../../meshes/', '"' + str(SRC / "meshes") + "/"))
    return p


def line_of(text, needle):
    for i, l in enumerate(text.splitlines(), 1):
        if needle in l:
            return i
    raise AssertionError(needle)


with tempfile.TemporaryDirectory() as tmp:
    # --- bad inputs: one message each, exit code 2 -------------------------------------
    bad = {
        "misspelt key": (BASE.replace("viscosity = 1e-3", "viscosty = 1e-3"), "viscosty = 1e-3",
                         r"^error: unknown key fluid\.viscosty \(.*misspelt_key\.toml:(\d+)\); did you mean fluid\.viscosity\?$"),
        "wrong type": (BASE.replace("density = 1000.0", 'density = "water"'), 'density = "water"',
                       r'^error: fluid\.density must be a number, got "water" \(.*wrong_type\.toml:(\d+)\)$'),
        "negative viscosity": (BASE.replace("viscosity = 1e-3", "viscosity = -1e-3"), "viscosity = -1e-3",
                               r"^error: fluid\.viscosity must be > 0, got -0\.001 \(.*negative_viscosity\.toml:(\d+)\)$"),
        "unknown physical group": (BASE.replace("[boundary.walls]", "[boundary.wals]"), "[boundary.wals]",
                                   r"^error: .*boundary\.wals.*'wals'.*\(.*unknown_physical_group\.toml:(\d+)\)"),
    }
    for what, (text, needle, pattern) in bad.items():
        f = case_with(tmp, what.replace(" ", "_") + ".toml", text)
        rc, out, err = run("check", str(f))
        lines = [l for l in err.splitlines() if l.startswith("error:")]
        check(rc == 2, f"{what}: exit code 2 (got {rc})")
        check(len(lines) >= 1, f"{what}: an error message")
        m = re.search(pattern, lines[0] if lines else "", re.M)
        check(m is not None, f"{what}: message names key, value, file:line: {lines[:1]}")
        if m and m.groups():
            # the key's own line; for a group, the table header or the key under it
            want = line_of(text, needle)
            got = int(m.group(1))
            check(got == want or (what == "unknown physical group" and got == want + 1), f"{what}: right line number")
        if what != "unknown physical group":
            check(len(lines) == 1, f"{what}: exactly one message (got {len(lines)})")
        # run refuses the same input before computing or writing anything
        out_dir = pathlib.Path(tmp) / ("out_" + what.replace(" ", "_"))
        out_dir.mkdir()
        (out_dir / "keep.txt").write_text("earlier results")
        rc, _, _ = run("run", str(f), "--out", str(out_dir))
        check(rc == 2, f"{what}: run exits 2")
        check(sorted(os.listdir(out_dir)) == ["keep.txt"] and (out_dir / "keep.txt").read_text() == "earlier results",
              f"{what}: nothing written or lost in the output folder")

    # --- bad --set ------------------------------------------------------------------------
    good = case_with(tmp, "good.toml", BASE)
    rc, _, err = run("check", str(good), "--set", "fluid.viscosity=-2")
    check(rc == 2 and "fluid.viscosity must be > 0, got -2 (--set fluid.viscosity=-2)" in err, "bad --set names the override")
    rc, _, err = run("check", str(good), "--set", "boundary.walls.kind=wal")
    check(rc == 2 and "boundary.walls.kind must be one of" in err, "bad choice in --set")

    # --- help, version, keys ------------------------------------------------------------
    rc, out, _ = run("--version")
    check(rc == 0 and out.startswith("sortflow "), "--version")
    rc, out, _ = run("--help")
    check(rc == 0 and "Examples:" in out and "Exit codes" in out, "--help has examples and exit codes")
    rc, out, _ = run("check", str(good), "--keys")
    check(rc == 0 and "fluid.viscosity" in out and "Pa s" in out, "check --keys documents every key")
    rc, _, _ = run("frobnicate")
    check(rc == 2, "unknown subcommand exits 2")

    # --- a real run: resolved case, XDMF + HDF5 read back with h5py ------------------------
    out_dir = pathlib.Path(tmp) / "run"
    rc, out, err = run("run", str(good), "--smoke", "--out", str(out_dir))
    check(rc == 0, f"smoke run succeeds ({err[-300:]})")
    resolved = (out_dir / "case.resolved.toml").read_text() if (out_dir / "case.resolved.toml").exists() else ""
    check("viscosity = 0.001" in resolved and "log_every" in resolved, "case.resolved.toml with defaults filled")
    xdmf = out_dir / "fluid.xdmf"
    check(xdmf.exists(), "fluid.xdmf written")
    try:
        import h5py

        text = xdmf.read_text()
        items = re.findall(r'<DataItem Dimensions="([0-9 ]+)"[^>]*>([^:<]+):([^<]+)</DataItem>', text)
        check(len(items) > 2, "XDMF references datasets")
        with h5py.File(out_dir / "fluid.h5", "r") as h5:
            for dims, fname, path in items:
                shape = tuple(int(x) for x in dims.split())
                check(path in h5 and h5[path].shape == shape, f"dataset {path} has shape {shape}")
            n_cells = h5["/mesh/topology"].shape[0]
            check(f'NumberOfElements="{n_cells}"' in text, "NumberOfElements matches the topology")
            check(h5["/mesh/topology"][()].min() == 0, "0-based connectivity")
    except ImportError:
        check(False, "h5py available (python3-h5py)")

    # --- post: the run folder's case kind chooses the script and the options it takes ------
    rc, _, err = run("post", str(out_dir), "--cycles", "0,1")
    check(rc == 2 and "--cycles" in err and '"fluid"' in err,
          f"post refuses a jig option on a fluid run folder, naming it ({err.strip()[:200]})")
    rc, out, _ = run("post", "--help")
    check(rc == 0 and "--measured" in out and "--cycles" in out, "post --help lists the case kinds' options")

# --- output folder: unwritable or full, an error with the path, never a crash -------------
with tempfile.TemporaryDirectory() as tmp:
    case = case_with(tmp, "channel.toml", (SRC / "cases/examples/channel2d.toml").read_text())
    blocker = pathlib.Path(tmp) / "a_file"
    blocker.write_text("not a folder")
    rc, _, err = run("run", str(case), "--smoke", "--quiet", "--out", str(blocker / "out"))
    check(rc == 2 and str(blocker / "out") in err and "cannot create" in err,
          f"an output folder under a file: exit 2 naming the path ({rc}, {err.strip()[:200]})")
    # A full disk: a 200 kB tmpfs (needs root and mount rights; reported, not failed, without).
    full = pathlib.Path(tmp) / "full"
    full.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(full)],
                             capture_output=True).returncode == 0
    if not mounted:
        print("skip full-disk check: cannot mount a small tmpfs here")
    else:
        try:
            rc, _, err = run("run", str(case), "--quiet", "--set", "time.end=0.5", "--out", str(full / "out"))
            check(rc == 1 and "is full" in err and str(full / "out") in err,
                  f"a full output folder: a run failure naming the folder, no crash ({rc}, {err.strip()[-200:]})")
            lines = (full / "out" / "solver.csv").read_text().splitlines()
            n = len(lines[0].split(","))
            check(all(len(l.split(",")) == n for l in lines), "no torn line in solver.csv on a full disk")
        finally:
            subprocess.run(["umount", str(full)])

# --- a meshing error raised inside gmsh: exit 2 naming the mesh and the parameter ---------
rc, _, err = run("check", str(SRC / "cases/jig/demo.toml"), "--set", "mesh.parameters.lc=-1e308")
check(rc == 2 and "jig_tank.geo" in err and "lc = -1e+308" in err,
      f"a negative mesh size: exit 2 naming the mesh and its parameter ({rc}, {err.strip()[:200]})")

# --- a likely mistake that is valid input: a warning before the run ----------------------
with tempfile.TemporaryDirectory() as tmp:
    # the pile's box moved 1 cm along +x: the first lattice column starts behind its -x face
    rc, _, err = run("run", str(SRC / "cases/examples/pile.toml"), "--quiet", "--out", str(pathlib.Path(tmp) / "o"),
                     "--set", "obstacles.box.lo=[0.01,0,0]", "--set", "time.end=0.004")
    check(rc == 0 and re.search(r'warning: obstacle "box": \d+ grain\(s\) start behind a plane', err) is not None,
          f"grains behind a box face: a warning naming the obstacle ({err.strip()[:200]})")
    rc, _, err = run("run", str(SRC / "cases/examples/pile.toml"), "--quiet", "--out", str(pathlib.Path(tmp) / "p"),
                     "--set", "time.end=0.004")
    check(rc == 0 and "start behind" not in err and "start overlapping" not in err, "the example itself: no warning")

print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)
