#!/usr/bin/python3
"""Round turbulent air jet, side by side: OpenFOAM (simpleFoam, standard k-epsilon) and sortflow.

The jet (issue 18, docs/PERFORMANCE.md "Round jet: sortflow and OpenFOAM"):

  * exit: the incompressible equivalent of a 1 bar (gauge) supply through a d_e = 2 mm nozzle
    (docs/MODEL.md, "Nozzle exit conditions"; fluid_fem/nozzle_exit.h): choked exit, notional
    nozzle d = d_eq = 2.20764 mm, U_e = U_eq = 323.886 m/s, into ambient air at 293.15 K,
    101325 Pa (rho_a = 1.20433 kg/m^3, nu = 1.50567e-5 m^2/s): Re = U_e d / nu = 4.75e4;
  * domain: the axisymmetric half-plane x in [0, 80 d] (x the jet axis), r in [0, 20 d]; the
    exit r < d/2 and a wall (the nozzle plate) r in [d/2, 20 d] at x = 0; open side r = 20 d and
    outlet x = 80 d at total pressure 0 (ambient air drawn in where the jet entrains it);
  * OpenFOAM: a 5 degree wedge from blockMesh (openfoam/system/blockMeshDict, 14 000 cells,
    0.05 d radially in the exit and the shear layer, 0.10 d -> 1.0 d axially), simpleFoam
    (SIMPLEC) with the standard k-epsilon (Launder & Spalding 1974), wall functions on the
    plate; exit turbulence from an intensity I = 5 %: k = 3/2 (I U_e)^2 = 393.38 m^2/s^2 and a
    length scale l = 0.07 d: eps = C_mu^(3/4) k^(3/2) / l = 8.296e6 m^2/s^3;
  * steady field: the first SIMPLE iteration n at which the axis velocity at x = 10, 30, 50 d
    (a probes function object, every iteration) differs by at most 2e-4 (relative) from its
    value 100 iterations earlier, and stays so for 100 more; run.py then stops the run (stopAt writeNow) and reports the
    wall time to n (OpenFOAM's ClockTime) and the last initial residuals. (No residualControl:
    on a wedge the normalised residual of the near-zero Uz stays O(0.04).)

Printed per run (1 and 2 ranks, decomposePar + mpirun for 2): U/U_e on the axis at x = 10,
30, 50 d; the decay constant B and virtual origin x0 from a least-squares fit of
U_e/u_c = (x - x0)/(B d) over 20 <= x/d <= 60; the potential core length (x where u_c falls to
0.95 U_e, and x0 + B d where the fitted line reaches U_e/u_c = 1); the momentum flux
J(x) = 2 pi int (u^2 + p) r dr over the whole section, over J_e = U_e^2 pi d^2/4 at several x;
the volume flux Q(x)/Q_e (entrainment); iterations and wall time to the steady field. Then
one `RESULT nozzle_jet ...` line.

sortflow side: `--sortflow` runs `sortflow run cases/examples/nozzle_jet.toml` (build/sortflow)
on the same rank counts and prints the same quantities from its last field (the axis nodes, the
sections interpolated in its triangles), whether it reached its steady tolerances, its
pseudo-steps and wall time (see run_sortflow); `--sortflow-set KEY=VALUE` passes case keys
(e.g. turbulence.pope_correction=true, mesh.parameters.h=0.025). Needs python3-h5py and
python3-matplotlib (its triangle interpolator) besides numpy.

Usage (after scripts/install-peers):

    python3 bench/peers/nozzle_jet/run.py                 # OpenFOAM on 1 and 2 ranks
    python3 bench/peers/nozzle_jet/run.py --ranks 1       # one rank only
    python3 bench/peers/nozzle_jet/run.py --post-only     # re-read finished runs
    python3 bench/peers/nozzle_jet/run.py --post-only --sortflow   # + run sortflow (1, 2 ranks)

Runs in build/peers/nozzle_jet/np<N> (override with --work). Needs python3-numpy.
"""
import argparse
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]

# The jet (see the docstring; the numbers of fluid_fem/nozzle_exit for 1 bar, d_e = 2 mm).
D = 2.20764e-3  # m, exit diameter (notional nozzle)
U_E = 323.886  # m/s, exit velocity
WEDGE_DEG = 5.0  # total wedge angle of the blockMeshDict
STATIONS = (10.0, 30.0, 50.0)  # x/d of the centreline velocities
FIT = (20.0, 60.0)  # x/d range of the decay fit
FLUX_STATIONS = (1.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
# steady field: the axis velocity at 10, 30, 50 d changes by at most STEADY_TOL (relative) over
# STEADY_WINDOW SIMPLE iterations
STEADY_TOL = 2e-4
STEADY_WINDOW = 100


def foam_env():
    env = dict(os.environ)
    # Debian's openfoam finds its etc/ (controlDict, cellModels) through WM_PROJECT_DIR.
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    return env


def run(cmd, case, log):
    with open(case / log, "w") as f:
        r = subprocess.run(cmd, cwd=case, stdout=f, stderr=subprocess.STDOUT, env=foam_env())
    if r.returncode != 0:
        sys.exit(f"run.py: {' '.join(cmd)} failed (exit {r.returncode}), see {case / log}")


def axis_probes(case):
    """(iterations, u_x at the probes x = 10, 30, 50 d) from the probes function object."""
    f = case / "postProcessing/axis/0/U"
    if not f.exists():
        return np.zeros(0), np.zeros((0, 3))
    its, rows = [], []
    for line in f.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        vec = re.findall(r"\(([^()]*)\)", line)
        if len(vec) != 3:
            continue  # a line being written
        its.append(float(line.split()[0]))
        rows.append([float(v.split()[0]) for v in vec])
    return np.array(its), np.array(rows)


def steady_iteration(case):
    """First iteration n with max over the probes |u(m) - u(m - W)| / |u(m)| <= STEADY_TOL for
    every m in [n, n + W]; None before."""
    its, u = axis_probes(case)
    if len(its) <= STEADY_WINDOW:
        return None
    change = np.max(np.abs(u[STEADY_WINDOW:] - u[:-STEADY_WINDOW]) / np.abs(u[STEADY_WINDOW:]), axis=1)
    # ... and at every iteration of the next W (no turning point of a transient taken for steady)
    good = change <= STEADY_TOL
    for i in np.nonzero(good)[0]:
        if i + STEADY_WINDOW < len(good) and good[i : i + STEADY_WINDOW + 1].all():
            return int(its[i + STEADY_WINDOW])
    return None


def run_openfoam(case, ranks):
    """Fresh case folder, mesh, solve; returns the solver's wall time (s)."""
    if case.exists():
        shutil.rmtree(case)
    shutil.copytree(HERE / "openfoam", case)
    shutil.copytree(case / "0.orig", case / "0")
    run(["blockMesh"], case, "log.blockMesh")
    if ranks > 1:
        d = (case / "system/decomposeParDict").read_text()
        (case / "system/decomposeParDict").write_text(
            re.sub(r"numberOfSubdomains\s+\d+;", f"numberOfSubdomains {ranks};", d)
            .replace("n (2 1 1)", f"n ({ranks} 1 1)"))
        run(["decomposePar"], case, "log.decomposePar")
        cmd = ["mpirun", "--oversubscribe", "-np", str(ranks), "simpleFoam", "-parallel"]
    else:
        cmd = ["simpleFoam"]
    t0 = time.perf_counter()
    with open(case / "log.simpleFoam", "w") as log:
        proc = subprocess.Popen(cmd, cwd=case, stdout=log, stderr=subprocess.STDOUT, env=foam_env())
        stopped = False
        while proc.poll() is None:
            time.sleep(2.0)
            if not stopped and steady_iteration(case) is not None:
                # runTimeModifiable: simpleFoam re-reads controlDict, writes this iteration, ends
                cd = case / "system/controlDict"
                cd.write_text(cd.read_text().replace("stopAt          endTime;",
                                                     "stopAt          writeNow;"))
                stopped = True
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"run.py: {' '.join(cmd)} failed (exit {proc.returncode}), see {case}/log.simpleFoam")
    if ranks > 1:
        run(["reconstructPar"], case, "log.reconstructPar")
    run(["postProcess", "-func", "writeCellCentres"], case, "log.cellCentres")
    run(["postProcess", "-func", "writeCellVolumes", "-latestTime"], case, "log.cellVolumes")
    (case / "wall_seconds").write_text(f"{wall:.3f}\n")
    return wall


# --- reading OpenFOAM ASCII fields ------------------------------------------------------------

def read_internal(path):
    """The internalField of an ASCII volScalarField/volVectorField as a numpy array."""
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<(scalar|vector)>\s*(\d+)\s*\(", text)
    if not m:
        m = re.search(r"internalField\s+uniform\s+([^;]+);", text)
        raise ValueError(f"{path}: uniform internalField {m.group(1) if m else '?'}")
    n = int(m.group(2))
    body = text[m.end():]
    if m.group(1) == "scalar":
        vals = np.array(body.split(None, n)[:n], dtype=float)
    else:
        nums = re.findall(r"\(([^()]*)\)", body[: body.find("\n)\n") + 3])[:n]
        vals = np.array([list(map(float, s.split())) for s in nums])
    assert len(vals) == n, path
    return vals


def time_dirs(case):
    out = []
    for p in case.iterdir():
        try:
            out.append((float(p.name), p))
        except ValueError:
            pass
    return [p for _, p in sorted(out) if float(p.name) > 0]


def centreline(C, U):
    """(x/d, u/U_e) of the first radial row of cells (centroids at r < 0.05 d), by x."""
    r = np.hypot(C[:, 1], C[:, 2])
    sel = r < 0.05 * D
    order = np.argsort(C[sel, 0])
    return C[sel, 0][order] / D, U[sel, 0][order] / U_E


def read_points(case):
    """constant/polyMesh/points (ASCII) as an (n, 3) array."""
    text = (case / "constant/polyMesh/points").read_text()
    m = re.search(r"^(\d+)\s*\(", text, re.M)
    n = int(m.group(1))
    nums = re.findall(r"\(([^()]*)\)", text[m.end():])[:n]
    return np.array([list(map(float, t.split())) for t in nums])


def section_fluxes(case, C, V, U, p):
    """Per column of cells (one x-interval of the structured mesh): x/d, Q/Q_e and J/J_e."""
    # the columns' x-intervals: the distinct x of the mesh points (both blocks share them)
    edges = np.unique(np.round(read_points(case)[:, 0] / D, 9))
    idx = np.clip(np.searchsorted(edges, C[:, 0] / D) - 1, 0, len(edges) - 2)
    w = np.diff(edges) * D
    mid = 0.5 * (edges[1:] + edges[:-1])
    full = 360.0 / WEDGE_DEG  # the wedge is this fraction of the revolution
    area = V / w[idx]  # (dx r dtheta dr) / dx: the wedge's share of the annulus 2 pi r dr
    n = len(w)
    Q = np.bincount(idx, U[:, 0] * area, n) * full
    Ju = np.bincount(idx, U[:, 0] ** 2 * area, n) * full
    Jp = np.bincount(idx, p * area, n) * full
    a_e = math.pi * D * D / 4.0
    return mid, Q / (U_E * a_e), Ju / (U_E ** 2 * a_e), (Ju + Jp) / (U_E ** 2 * a_e)


def log_summary(case):
    log = (case / "log.simpleFoam").read_text()
    iters = re.findall(r"^Time = (\d+)", log, re.M)
    clock = re.findall(r"ExecutionTime = ([\d.e+-]+) s\s+ClockTime = ([\d.e+-]+) s", log)
    res = {}
    for f in ("Ux", "Uy", "p", "k", "epsilon"):
        r = re.findall(rf"Solving for {f}, Initial residual = ([\d.e+-]+)", log)
        res[f] = float(r[-1]) if r else float("nan")
    # ClockTime (wall seconds since the solver started) at the end of each iteration
    clock_at, cpu_at = {}, {}
    for block in re.split(r"^Time = ", log, flags=re.M)[1:]:
        m = re.search(r"ExecutionTime = ([\d.e+-]+) s\s+ClockTime = ([\d.e+-]+) s", block)
        if m:
            cpu_at[int(block.split()[0])] = float(m.group(1))
            clock_at[int(block.split()[0])] = float(m.group(2))
    n = steady_iteration(case)
    return {
        "iterations": int(iters[-1]) if iters else 0,
        "steady_iteration": n,
        "steady_clock": clock_at.get(n, float("nan")) if n else float("nan"),
        "steady_cpu": cpu_at.get(n, float("nan")) if n else float("nan"),
        "converged": n is not None,
        "cpu": float(clock[-1][0]) if clock else float("nan"),
        "clock": float(clock[-1][1]) if clock else float("nan"),
        "residuals": res,
    }


def analyse(case):
    times = time_dirs(case)
    last = times[-1]
    C = read_internal(case / "0" / "C") if (case / "0" / "C").exists() else read_internal(last / "C")
    V = read_internal(last / "V")
    U = read_internal(last / "U")
    p = read_internal(last / "p")
    xd, uc = centreline(C, U)
    out = {"time": last.name, "xd": xd, "uc": uc}
    out["stations"] = [float(np.interp(s, xd, uc)) for s in STATIONS]
    m = (xd >= FIT[0]) & (xd <= FIT[1])
    slope, icpt = np.polyfit(xd[m], 1.0 / uc[m], 1)
    out["B"] = 1.0 / slope
    out["x0"] = -icpt / slope
    out["fit_rms"] = float(np.sqrt(np.mean((np.polyval([slope, icpt], xd[m]) - 1.0 / uc[m]) ** 2)))
    below = np.nonzero(uc < 0.95)[0]
    if len(below):
        i = below[0]
        out["core95"] = float(np.interp(0.95, [uc[i], uc[i - 1]], [xd[i], xd[i - 1]]))
    else:
        out["core95"] = float("nan")
    out["core_fit"] = out["x0"] + out["B"]
    rel = uc / uc[0]  # the axis speed over its exit value (a top hat: 1 at the exit)
    below = np.nonzero(rel < 0.95)[0]
    out["core95_centre"] = (float(np.interp(0.95, [rel[below[0]], rel[below[0] - 1]],
                                            [xd[below[0]], xd[below[0] - 1]])) if len(below) else float("nan"))
    cols, Q, Ju, J = section_fluxes(case, C, V, U, p)
    out["flux"] = [(s, float(np.interp(s, cols, Q)), float(np.interp(s, cols, Ju)),
                    float(np.interp(s, cols, J))) for s in FLUX_STATIONS]
    # steadiness: the centreline at 30 d in the previous write
    if len(times) >= 2:
        up = read_internal(times[-2] / "U")
        _, ucp = centreline(C, up)
        out["change30"] = abs(np.interp(30.0, xd, uc) - np.interp(30.0, xd, ucp)) / np.interp(30.0, xd, uc)
        out["change_iters"] = float(last.name) - float(times[-2].name)
    out.update(log_summary(case))
    return out


def analyse_sortflow_field(run_dir, rho=1.20433):
    """The last field of a sortflow run (fluid.h5: P1 nodal u, p on the (x, r) half-plane):
    the axis velocity (the nodes on r = 0), the same fit, core and station values as
    analyse(), and J(x) = 2 pi int (u_x^2 + p/rho) r dr, Q(x) = 2 pi int u_x r dr over the
    whole section r in [0, 20 d] (linear interpolation in the triangles, 4001 points)."""
    import h5py
    import matplotlib.tri as mtri
    with h5py.File(run_dir / "fluid.h5", "r", locking=False) as f:
        X = f["/mesh/geometry"][:, :2]
        T = f["/mesh/topology"][:]
        last = sorted(k for k in f.keys() if k.startswith("step_"))[-1]
        U = f[last]["velocity"][:, 0]
        p = f[last]["pressure"][:]
    axis = np.nonzero(np.abs(X[:, 1]) < 1e-9 * D)[0]
    order = axis[np.argsort(X[axis, 0])]
    xd, uc = X[order, 0] / D, U[order] / U_E
    out = {"xd": xd, "uc": uc, "stations": [float(np.interp(s, xd, uc)) for s in STATIONS]}
    m = (xd >= FIT[0]) & (xd <= FIT[1])
    slope, icpt = np.polyfit(xd[m], 1.0 / uc[m], 1)
    out["B"], out["x0"] = 1.0 / slope, -icpt / slope
    out["fit_rms"] = float(np.sqrt(np.mean((np.polyval([slope, icpt], xd[m]) - 1.0 / uc[m]) ** 2)))
    below = np.nonzero(uc < 0.95)[0]
    out["core95"] = (float(np.interp(0.95, [uc[below[0]], uc[below[0] - 1]], [xd[below[0]], xd[below[0] - 1]]))
                     if len(below) else float("nan"))
    out["core_fit"] = out["x0"] + out["B"]
    # the same, relative to the axis speed at the exit (a rounded exit profile has U_c > U_e there)
    rel = uc / uc[0]
    below = np.nonzero(rel < 0.95)[0]
    out["core95_centre"] = (float(np.interp(0.95, [rel[below[0]], rel[below[0] - 1]],
                                            [xd[below[0]], xd[below[0] - 1]])) if len(below) else float("nan"))
    tri = mtri.Triangulation(X[:, 0], X[:, 1], T)
    iu, ip = mtri.LinearTriInterpolator(tri, U), mtri.LinearTriInterpolator(tri, p)
    r = np.linspace(0.0, X[:, 1].max() * (1 - 1e-9), 4001)
    a_e = math.pi * D * D / 4.0
    flux = []
    for s in FLUX_STATIONS:
        x = np.full_like(r, s * D)
        u = np.asarray(iu(x, r).filled(0.0))
        pk = np.asarray(ip(x, r).filled(0.0)) / rho
        q = 2 * math.pi * np.trapz(u * r, r)
        ju = 2 * math.pi * np.trapz(u * u * r, r)
        jp = 2 * math.pi * np.trapz(pk * r, r)
        flux.append((s, q / (U_E * a_e), ju / (U_E ** 2 * a_e), (ju + jp) / (U_E ** 2 * a_e)))
    out["flux"] = flux
    return out


def run_sortflow(args):
    """The sortflow side: `sortflow run cases/examples/nozzle_jet.toml` (steady k-epsilon on the
    axisymmetric mesh, its own steady loop and tolerances, plus any --sortflow-set KEY=VALUE) on
    each rank count: the axis velocities, fit, core, J and Q of its last field
    (analyse_sortflow_field), whether it reached its steady tolerances before time.end, the
    pseudo-steps and the wall time of the whole command (mesh generation included).
    Returns {ranks: {..., "steady", "steps", "wall"}}."""
    exe = REPO / "build/sortflow"
    if not exe.exists():
        print(f"sortflow: not run: {exe} not built (make test or scripts/configure + cmake --build)")
        return {}
    out = {}
    for n in args.ranks:
        work = args.work / f"sortflow_np{n}"
        cmd = ([] if n == 1 else ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(n)]) + [
            str(exe), "run", str(REPO / "cases/examples/nozzle_jet.toml"), "--quiet", "--out", str(work),
            "--set", f"time.end={args.sortflow_end}", "--set", "output.interval=1e9"]
        for kv in args.sortflow_set:
            cmd += ["--set", kv]
        print(f"sortflow: {n} rank(s) in {work} ...", flush=True)
        t0, c0 = time.time(), resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.time() - t0
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (c1.ru_utime + c1.ru_stime) - (c0.ru_utime + c0.ru_stime)  # all ranks
        rows = (work / "solver.csv").read_text().splitlines()
        t_last = float(rows[-1].split(",")[1])
        r = analyse_sortflow_field(work)
        r.update({"steady": t_last < args.sortflow_end * (1 - 1e-9), "steps": len(rows) - 1, "wall": wall,
                  "cpu": cpu})
        out[n] = r
    print(f"\nsortflow ({' '.join(args.sortflow_set) or 'the case file as it is'})")
    print(f"{'':34s}" + "".join(f"{f'sortflow {n} rank':>18s}" for n in out))

    def row(label, fmt, key):
        print(f"{label:34s}" + "".join(f"{fmt.format(key(r)):>18s}" for r in out.values()))

    for i, s in enumerate(STATIONS):
        row(f"u_c/U_e at x = {s:g} d", "{:.4f}", lambda r, i=i: r["stations"][i])
    row(f"B (fit {FIT[0]:g}-{FIT[1]:g} d)", "{:.3f}", lambda r: r["B"])
    row("x0/d (virtual origin)", "{:.2f}", lambda r: r["x0"])
    row("fit rms of U_e/u_c", "{:.2e}", lambda r: r["fit_rms"])
    row("potential core: u_c = 0.95 U_e (d)", "{:.2f}", lambda r: r["core95"])
    row("potential core: x0 + B d (d)", "{:.2f}", lambda r: r["core_fit"])
    row("core: u_c = 0.95 u_c(0) (d)", "{:.2f}", lambda r: r["core95_centre"])
    for j, s in enumerate(FLUX_STATIONS):
        row(f"J/J_e at {s:g} d (u^2+p | u^2)", "{}",
            lambda r, j=j: f"{r['flux'][j][3]:.3f} | {r['flux'][j][2]:.3f}")
    for j, s in enumerate(FLUX_STATIONS):
        row(f"Q/Q_e at {s:g} d", "{:.2f}", lambda r, j=j: r["flux"][j][1])
    row("steady (its tolerances)", "{}", lambda r: "yes" if r["steady"] else "NOT")
    row("pseudo-time steps", "{}", lambda r: f"{r['steps']}")
    row("wall | CPU, whole run (s)", "{}", lambda r: f"{r['wall']:.1f} | {r['cpu']:.1f}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--work", type=Path, default=REPO / "build/peers/nozzle_jet")
    ap.add_argument("--post-only", action="store_true", help="analyse finished runs only")
    ap.add_argument("--sortflow", action="store_true", help="also run the sortflow side")
    ap.add_argument("--sortflow-end", type=float, default=10.0,
                    help="pseudo-time limit of the sortflow run, s (it stops earlier when steady)")
    ap.add_argument("--sortflow-set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case key for the sortflow run (repeatable), e.g. turbulence.pope_correction=true")
    args = ap.parse_args()
    if not args.post_only and shutil.which("simpleFoam") is None:
        sys.exit("run.py: simpleFoam not found: run scripts/install-peers first")

    results = {}
    for n in args.ranks:
        case = args.work / f"np{n}"
        if not args.post_only:
            print(f"openfoam: {n} rank(s) in {case} ...", flush=True)
            run_openfoam(case, n)
        r = analyse(case)
        r["wall"] = float((case / "wall_seconds").read_text())
        results[n] = r

    print(f"\nRound jet, d = {D * 1e3:.5g} mm, U_e = {U_E:.6g} m/s, Re = {U_E * D / 1.50567e-5:.3g};"
          f" OpenFOAM v1912 simpleFoam, standard k-epsilon, {WEDGE_DEG:g} deg wedge")
    hdr = f"{'':34s}" + "".join(f"{f'OpenFOAM {n} rank':>18s}" for n in results)
    print(hdr)

    def row(label, fmt, key):
        print(f"{label:34s}" + "".join(f"{fmt.format(key(r)):>18s}" for r in results.values()))

    for i, s in enumerate(STATIONS):
        row(f"u_c/U_e at x = {s:g} d", "{:.4f}", lambda r, i=i: r["stations"][i])
    row(f"B (fit {FIT[0]:g}-{FIT[1]:g} d)", "{:.3f}", lambda r: r["B"])
    row("x0/d (virtual origin)", "{:.2f}", lambda r: r["x0"])
    row("fit rms of U_e/u_c", "{:.2e}", lambda r: r["fit_rms"])
    row("potential core: u_c = 0.95 U_e (d)", "{:.2f}", lambda r: r["core95"])
    row("potential core: x0 + B d (d)", "{:.2f}", lambda r: r["core_fit"])
    row("core: u_c = 0.95 u_c(0) (d)", "{:.2f}", lambda r: r["core95_centre"])
    for j, s in enumerate(FLUX_STATIONS):
        row(f"J/J_e at {s:g} d (u^2+p | u^2)", "{}",
            lambda r, j=j: f"{r['flux'][j][3]:.3f} | {r['flux'][j][2]:.3f}")
    for j, s in enumerate(FLUX_STATIONS):
        row(f"Q/Q_e at {s:g} d", "{:.2f}", lambda r, j=j: r["flux"][j][1])
    row("SIMPLE iterations run", "{}", lambda r: f"{r['iterations']}")
    row("steady at iteration", "{}", lambda r: f"{r['steady_iteration']}" if r["converged"] else "not")
    for f in ("Ux", "Uy", "p", "k", "epsilon"):
        row(f"last initial residual {f}", "{:.1e}", lambda r, f=f: r["residuals"][f])
    row("u_c(30 d) change, last write", "{}",
        lambda r: f"{r.get('change30', float('nan')):.1e}/{r.get('change_iters', 0):.0f} it")
    row("wall | CPU to steady (s)", "{}", lambda r: f"{r['steady_clock']:.1f} | {r['steady_cpu']:.1f}")
    row("wall | CPU of the whole run (s)", "{}", lambda r: f"{r['wall']:.1f} | {r['cpu']:.1f}")

    sortflow = run_sortflow(args) if args.sortflow else {}

    parts = []
    for n, r in results.items():
        parts += [f"of{n}_uc10={r['stations'][0]:.4f}", f"of{n}_uc30={r['stations'][1]:.4f}",
                  f"of{n}_uc50={r['stations'][2]:.4f}", f"of{n}_B={r['B']:.3f}",
                  f"of{n}_x0={r['x0']:.2f}", f"of{n}_core95={r['core95']:.2f}",
                  f"of{n}_J50={r['flux'][5][3]:.3f}", f"of{n}_iters={r['steady_iteration']}",
                  f"of{n}_wall={r['steady_clock']:.1f}", f"of{n}_cpu={r['steady_cpu']:.1f}"]
    for n, r in sortflow.items():
        parts += [f"sf{n}_uc10={r['stations'][0]:.4f}", f"sf{n}_uc30={r['stations'][1]:.4f}",
                  f"sf{n}_uc50={r['stations'][2]:.4f}", f"sf{n}_B={r['B']:.3f}",
                  f"sf{n}_x0={r['x0']:.2f}", f"sf{n}_core95={r['core95']:.2f}",
                  f"sf{n}_J50={r['flux'][5][3]:.3f}", f"sf{n}_steady={int(r['steady'])}",
                  f"sf{n}_steps={r['steps']}", f"sf{n}_wall={r['wall']:.1f}", f"sf{n}_cpu={r['cpu']:.1f}"]
    print("RESULT nozzle_jet " + " ".join(parts))


if __name__ == "__main__":
    main()
