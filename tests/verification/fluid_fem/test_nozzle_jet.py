#!/usr/bin/python3
"""The steady round air jet of cases/examples/nozzle_jet.toml (issue 18's acceptance), label long.

Runs the real case file (axisymmetric, rounded exit, the default mesh) with the three closures
and asserts, from the last field (bench/peers/nozzle_jet/run.py's analyse_sortflow_field: the
axis nodes, J(x) = 2 pi int (u_x^2 + p/rho) r dr and Q(x) over whole sections):

  * every run reached its steady tolerances before time.end (the steady loop converges);
  * momentum flux J(x)/J_e within 5 % of 1 at 1, 10, ..., 70 d (issue 18), and constant along
    the jet within 2 % from 10 to 70 d: the open boundaries (pressure 0, zero viscous traction)
    bring no axial momentum in, so J changes only by the discretisation's momentum error and
    the section integration (measured 0.1-1 % on the earlier top-hat runs);
  * standard k-epsilon: B of U_e/u_c = (x - x0)/(B d) over 20-60 d within 10 % of OpenFOAM's
    standard k-epsilon on the same jet and domain (5.22, docs/PERFORMANCE.md: the same model,
    another discretisation) and below the measured 5.8 (the round-jet anomaly: the standard
    model spreads a round jet too fast, S.B. Pope, AIAA J. 16 (1978)); potential core (axis
    speed at 0.95 of its exit value) in 4-7 d (issue 18);
  * Pope's correction: less spreading, so a larger B than the standard model's (by at least
    10 %: the correction's purpose is the 20-30 % too fast spreading of the standard model);
  * uniform nu_T = alpha U_e d, alpha = 3/(32 x 5.8), ramped in over 0-5 d: B within 10 % of
    the closed form 3 U_e d/(32 nu_T) = 5.8 (docs/MODEL.md §1.3, Schlichting's jet with
    nu + nu_T, a point source of the same momentum flux; the ramp and the virtual origin
    enter the 20-60 d fit by a few per cent).

Usage: test_nozzle_jet.py SORTFLOW SOURCE_DIR WORK_DIR
"""
import importlib.util
import subprocess
import sys
from pathlib import Path

exe, src, work = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
spec = importlib.util.spec_from_file_location("nozzle_jet_peer", src / "bench/peers/nozzle_jet/run.py")
peer = importlib.util.module_from_spec(spec)
spec.loader.exec_module(peer)

END = 10.0  # time.end of the case: a run that stops before it is steady
RUNS = {
    "standard": [],
    "pope": ["turbulence.pope_correction=true"],
    # ν_T = α U_e d, α = 3/(32·5.8) = 0.0161638, U_e d = 0.715027 m²/s, ramped over 5 d
    "uniform": ["fluid.turbulence=uniform", 'fluid.eddy_viscosity="0.0115577*min(1, x/0.0110382)"',
                "solver.newton=converged"],
}

failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


results = {}
for name, sets in RUNS.items():
    out = work / name
    cmd = [str(exe), "run", str(src / "cases/examples/nozzle_jet.toml"), "--quiet", "--out", str(out),
           "--set", f"time.end={END}", "--set", "output.interval=1e9"]
    for kv in sets:
        cmd += ["--set", kv]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    r = peer.analyse_sortflow_field(out)
    rows = (out / "solver.csv").read_text().splitlines()
    r["steady"] = float(rows[-1].split(",")[1]) < END * (1 - 1e-9)
    r["steps"] = len(rows) - 1
    results[name] = r
    J = {s: j for s, _, _, j in r["flux"]}
    print(f"{name}: {r['steps']} steps, u_c/U_e at 10, 30, 50 d {r['stations'][0]:.4f} {r['stations'][1]:.4f} "
          f"{r['stations'][2]:.4f}, B {r['B']:.3f}, x0 {r['x0']:.2f} d, core {r['core95_centre']:.2f} d, "
          f"J/J_e " + " ".join(f"{s:g}:{j:.4f}" for s, j in J.items()))
    check(r["steady"], f"{name}: steady before time.end ({r['steps']} pseudo-steps)")
    check(all(abs(j - 1.0) <= 0.05 for j in J.values()), f"{name}: J/J_e within 5 % of 1 at every station")
    along = [j for s, j in J.items() if s >= 10]
    check(max(along) / min(along) - 1.0 <= 0.02,
          f"{name}: J constant within 2 % from 10 to 70 d ({min(along):.4f}-{max(along):.4f})")

std, pope, uni = results["standard"], results["pope"], results["uniform"]
check(abs(std["B"] / 5.22 - 1.0) <= 0.10, f"standard: B = {std['B']:.3f} within 10 % of OpenFOAM's 5.22")
check(std["B"] < 5.8, f"standard: B = {std['B']:.3f} below the measured 5.8 (round-jet anomaly)")
check(4.0 <= std["core95_centre"] <= 7.0, f"standard: potential core {std['core95_centre']:.2f} d in 4-7 d")
check(pope["B"] >= 1.10 * std["B"], f"pope: B = {pope['B']:.3f} at least 10 % above the standard {std['B']:.3f}")
check(abs(uni["B"] / 5.8 - 1.0) <= 0.10, f"uniform: B = {uni['B']:.3f} within 10 % of the closed form 5.8")
if failures:
    sys.exit(f"{len(failures)} check(s) failed")
print("all checks passed")
