#!/usr/bin/env python3
"""The dry sorter-like smoke case of issue 18: grains falling across one nozzle's air jet are
deflected (cases/examples/jet_deflection.toml, the grains runner with [one_way] jet copies).

1. The jet field: cases/examples/nozzle_jet.toml, the 1 bar nozzle's axisymmetric k-epsilon
   jet, run coarse (FIELD_SETTINGS below) and exported as jet_field.h5 with its nozzle frame.
2. The smoke case with that field: a 5 mm beech sphere dropped at 2 m/s from 30 mm above the
   first copy's axis crosses it 50 mm from the nozzle; a rod of two 5 mm spheres crosses the
   second copy.
3. The deflection: the sphere's velocity along the jet axis once past the jet, dv_x, and its
   displacement along it at the end, against hand estimates of the impulse
   J = integral of F_drag,x dt along the straight path (the free fall without the jet:
   x = 50 mm, y = y0 + v0 t - g t^2/2), F_drag = gamma(|w|) w with the dallavalle law written
   out here (w = u - v, phi = 1, C_d = 1), dv = J/m:
   a. u from the exported field, P1 interpolation on its triangles done here (numpy), so the
      estimate shares the field with the run but none of its code (mapping, locator, drag,
      time stepping). Reasoning before the run: the straight path ignores that the sphere,
      picking up ~2 m/s along the jet while it crosses its ~10 mm core in ~5 ms, drifts
      ~4 mm downstream where the jet (u_c ~ 1/x) is ~8 % weaker, and that its own velocity
      cuts the slip by ~2 % (the drag by ~4 %): the run should give 0.85-0.95 of the
      estimate; checked within [0.7, 1.2].
   b. the self-similar round jet of the literature, u = u_c exp(-(r/(c (x - x0)))^2),
      u_c = B U_eq d_eq/(x - x0), B = 5.8, r_1/2 = 0.094 (x - x0) (c = 0.094/sqrt(ln 2)),
      x0 = 4 d_eq (Hussein, Capp & George, J. Fluid Mech. 258 (1994) 31-75), the notional
      exit U_eq, d_eq of the field's frame. Standard k-epsilon spreads a round jet ~20 %
      faster (the round-jet anomaly), so its J (~ u_c^2 b ~ 1/b at fixed momentum flux) is
      ~0.8 of this; the field is coarse and a few % from steady, and B scatters by ~10 %
      between experiments (u_c^2: 20 %): checked within the factor [0.5, 2].
   The rod: volume-equivalent diameter d_v = 5.95 mm (two 5 mm spheres 2.5 mm apart: volume
   110.4 mm^3), dv ~ A/m ~ 1/d_v at the same slip, so ~0.84 of the sphere's: checked within
   [0.63, 1.05] of the sphere's.

Usage: test_jet_deflection.py SORTFLOW_EXE SOURCE_DIR WORK_DIR
"""
import math
import pathlib
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np

EXE, SRC, WORK = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
# The coarse jet field: the exit cells 0.2 d (the example: 0.05 d), the far cells 8 h d, and
# pseudo-time steps growing from 1e-5 s by 1.2 per easy step up to 1e-3 s, to 0.02 s.
# The plate keeps the isotropic Nitsche form (C_n = C) the field was tuned with: this short
# coarse start-up (0.02 s of pseudo-time) is the jet's transient, and with the paper form (C_n
# = 2C, the default since issue 22) the plate slows it so much that the centreline at 50 mm has
# 1.2 instead of 66 m/s at 0.02 s (the converged field differs by 5 % at 10 d_eq only); the
# deflection checks need a developed jet, not a statement about the wall form.
FIELD_SETTINGS = ["mesh.parameters.h=0.2", "mesh.parameters.far=10", "time.pseudo_growth=1.2",
                  "time.dt_max=1e-3", "time.end=0.02", "output.interval=1",
                  "boundary.plate.penalty_form=isotropic"]
failures = []
G = 9.81


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(*args):
    t0 = time.time()
    p = subprocess.run([EXE, *args], capture_output=True, text=True, timeout=600)
    if p.returncode != 0:
        print(p.stdout[-3000:], p.stderr[-3000:])
        sys.exit(f"sortflow {' '.join(args)} failed with exit code {p.returncode}")
    return p.stdout, time.time() - t0


class Field:
    """The exported axisymmetric field: P1 interpolation of (u_s, u_r) at (s, r)."""

    def __init__(self, h5):
        with h5py.File(h5, "r") as f:
            self.xy = f["/mesh/geometry"][:, :2]
            self.tri = f["/mesh/topology"][:]
            steps = sorted(k for k in f if k.startswith("step_"))
            self.u = f[steps[-1]]["velocity"][:, :2]
            a = f["/jet"].attrs
            self.frame = {k: np.array(a[k]) for k in a}
        check(int(self.frame["axisymmetric"][0]) == 1, "the exported field is axisymmetric")
        self.x0 = float(self.frame["origin"][0])

    def strip(self, s):
        """The triangles that span x = x0 + s, with their barycentric maps."""
        x = self.x0 + s
        p = self.xy[self.tri]
        keep = (p[:, :, 0].min(axis=1) <= x) & (p[:, :, 0].max(axis=1) >= x)
        tri, p = self.tri[keep], p[keep]
        t = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # columns: edges
        return x, tri, p[:, 0], np.linalg.inv(t)

    def sample(self, s, r):
        """(u_s, u_r) at s and each r (zeros outside the mesh)."""
        x, tri, p0, tinv = self.strip(s)
        out = np.zeros((len(r), 2))
        for i, ri in enumerate(r):
            lam = np.einsum("tij,tj->ti", tinv, np.array([x, ri]) - p0)
            bary = np.column_stack([1 - lam.sum(axis=1), lam])
            inside = np.where((bary >= -1e-10).all(axis=1))[0]
            if len(inside):
                k = inside[0]
                out[i] = bary[k] @ self.u[tri[k]]
        return out


def dallavalle_gamma(w, d, rho, mu):
    """gamma = (pi d^2/4) (rho/2) (0.63 sqrt|w| + 4.8 sqrt(mu/(rho d)))^2, phi = 1, C_d = 1."""
    return math.pi * d * d / 4 * rho / 2 * (0.63 * np.sqrt(w) + 4.8 * math.sqrt(mu / (rho * d))) ** 2


def straight_path_impulse(u_of_y, d, rho, mu, y0, v0, t_end, n=20000):
    """J_x(t) along y = y0 + v0 t - g t^2/2 (no deflection), u_of_y(y) -> (u_x, u_y)."""
    t = np.linspace(0.0, t_end, n + 1)
    y, vy = y0 + v0 * t - 0.5 * G * t * t, v0 - G * t
    u = u_of_y(y)
    w = np.column_stack([u[:, 0], u[:, 1] - vy])
    fx = dallavalle_gamma(np.linalg.norm(w, axis=1), d, rho, mu) * w[:, 0]
    jx = np.concatenate([[0.0], np.cumsum(0.5 * (fx[1:] + fx[:-1]) * np.diff(t))])
    return t, jx


def grain_history(h5, grain_id):
    """Position and velocity of one grain at every output, by its id."""
    xs, vs = [], []
    with h5py.File(h5, "r") as f:
        for k in sorted(k for k in f if k.startswith("step_")):
            i = int(np.where(f[k]["id"][:].ravel() == grain_id)[0][0])
            xs.append(f[k]["position"][i])
            vs.append(f[k]["velocity"][i])
    return np.array(xs), np.array(vs)


if WORK.exists():
    shutil.rmtree(WORK)
WORK.mkdir(parents=True)
out, wall = run("run", str(SRC / "cases/examples/nozzle_jet.toml"), "--quiet", "--out", str(WORK / "jet"),
                *sum((["--set", s] for s in FIELD_SETTINGS), []))
h5 = WORK / "jet" / "jet_field.h5"
check(h5.exists(), f"the fluid run exported jet_field.h5 ({wall:.1f} s)")
print("\n".join(l for l in out.splitlines() if l.startswith(("jet", "fluid:"))))
field = Field(h5)
fr = field.frame
rho, mu = float(fr["density"][0]), float(fr["viscosity"][0])
d_eq, u_eq = float(fr["exit_diameter"][0]), float(fr["exit_velocity"][0])
check(abs(d_eq - 2.20764e-3) < 1e-7 and abs(u_eq - 323.89) < 0.05, f"frame: d_eq {d_eq:.6g} m, U_eq {u_eq:.5g} m/s")
check(list(fr["axis"]) == [1.0, 0.0, 0.0], "frame: the axis is +x")

case_out = WORK / "deflection"
out, wall = run("run", str(SRC / "cases/examples/jet_deflection.toml"), "--quiet", "--out", str(case_out),
                "--set", f"one_way.field={h5}")
print("\n".join(l for l in out.splitlines() if "one-way" in l))
xs, vs = grain_history(case_out / "grains.h5", 0)
xr, vr = grain_history(case_out / "grains.h5", 1)

D, RHO_P, S, Y0, V0 = 5e-3, 823.0, 0.05, xs[0][1], vs[0][1]
check(abs(xs[0][0] - S) < 1e-9 and abs(xs[0][2]) < 1e-9 and abs(Y0 - 0.03) < 1e-9 and abs(V0 + 2.0) < 1e-12,
      f"the sphere starts at (50, 30, 0) mm with v = (0, -2, 0) m/s: {xs[0]}, {vs[0]}")
t_end = 0.035
m = RHO_P * math.pi * D ** 3 / 6


def exported(y):
    ur = field.sample(S, np.abs(y))
    return np.column_stack([ur[:, 0], ur[:, 1] * np.sign(y)])


t, jx = straight_path_impulse(exported, D, rho, mu, Y0, V0, t_end)
dv_hand, dx_hand = jx[-1] / m, np.trapz(jx / m, t)
x_ss = S - 4 * d_eq
u_c, b = 5.8 * u_eq * d_eq / x_ss, 0.094 / math.sqrt(math.log(2)) * x_ss
_, jss = straight_path_impulse(lambda y: np.column_stack([u_c * np.exp(-(y / b) ** 2), 0 * y]), D, rho, mu, Y0, V0,
                               t_end)
dv_ss = jss[-1] / m
u_axis = field.sample(S, np.array([0.0]))[0, 0]
dv_run, dx_run = vs[-1][0], xs[-1][0] - S
dv_rod = vr[-1][0]
print(f"jet at 50 mm ({S / d_eq:.1f} d_eq): centreline u = {u_axis:.2f} m/s in the field, {u_c:.2f} m/s self-similar "
      f"(B = 5.8, x0 = 4 d_eq)")
print(f"sphere 5 mm: crosses the axis at {math.sqrt(V0 * V0 + 2 * G * Y0):.3f} m/s; deflection dv_x = {dv_run:.4f} m/s "
      f"(straight-path impulse, exported field: {dv_hand:.4f} m/s, ratio {dv_run / dv_hand:.3f}; self-similar jet: "
      f"{dv_ss:.4f} m/s, ratio {dv_run / dv_ss:.3f}); dx = {1e3 * dx_run:.2f} mm at t = {t_end} s (hand "
      f"{1e3 * dx_hand:.2f} mm)")
print(f"rod (two 5 mm spheres): dv_x = {dv_rod:.4f} m/s, {dv_rod / dv_run:.3f} of the sphere's")
check(0.7 <= dv_run / dv_hand <= 1.2, f"sphere deflection within [0.7, 1.2] of the exported-field impulse "
      f"({dv_run / dv_hand:.3f})")
check(0.5 <= dv_run / dv_ss <= 2.0, f"sphere deflection within [0.5, 2] of the self-similar jet's ({dv_run / dv_ss:.3f})")
check(0.63 <= dv_rod / dv_run <= 1.05, f"rod deflection within [0.63, 1.05] of the sphere's ({dv_rod / dv_run:.3f})")
check(abs(vs[-1][2]) < 1e-6 * abs(dv_run), f"no deflection across the jet (v_z = {vs[-1][2]:.2e} m/s)")
print(f"RESULT dv_run={dv_run:.5g} dv_hand={dv_hand:.5g} dv_selfsimilar={dv_ss:.5g} dx_run_mm={1e3 * dx_run:.4g} "
      f"dx_hand_mm={1e3 * dx_hand:.4g} dv_rod={dv_rod:.5g}")
if failures:
    sys.exit(f"{len(failures)} check(s) failed")
