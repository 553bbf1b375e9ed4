#!/usr/bin/python3
"""Side-by-side fluid step: sortflow's bench_fluid_step against legacy FEniCS (dolfin 2019.2).

The same discretisation on the same mesh, both sides on one rank:

  * mesh: exported by `bench_fluid_step --export-mesh PREFIX` (PREFIX.xml in dolfin's XML
    format + PREFIX_facets.txt, the boundary facets by group), i.e. the gmsh mesh of
    meshes/jig_tank.geo (lc = --size) that sortflow itself steps on;
  * P1-P1 velocity/pressure, plain Navier-Stokes (phi = 1, no grains), water (rho = 1000,
    mu = 1e-3), g = -9.81 e_y, backward Euler, dt = 1e-3 s, one Newton step per time step
    with the exact Jacobian (UFL `derivative`, which differentiates tau and tau_c too);
  * the weak form of docs/MODEL.md §1 / fluid_fem/vans_kernels.h: Galerkin terms with the degree-2
    tetrahedron rule, momentum advection and continuity integrated by parts, phi grad p not
    integrated by parts; PSPG + SUPG + LSIC at the centroid (1-point rule) with
      tau   = [(2/dt)^2 + (2|u|/h)^2 + (4 nu/h^2)^2]^(-1/2),
      tau_c = (h|u|/2) min(1, Re_h/3), Re_h = |u| h/(2 nu),  h = (6|K|/pi)^(1/3);
    the strong residual r = rho (u - u_n)/dt + rho[(grad u) u + u div u] + grad p - rho g;
  * boundaries as in bench_fluid_step: bottom inflow u_G = 0.28 e_y (Nitsche C = 100,
    continuity flux, upwinded momentum), walls no-slip by Nitsche C = 1000 (non-symmetric),
    top pressure p_ref = 0 (do-nothing, outflow momentum flux); h_n = 3|K|/|F|;
  * the same linear solver: GMRES(100) + ILU(0), rtol 1e-8, and the same preconditioner reuse
    as sortflow's PetscSystem (built on the first step, reused while the iteration count stays
    at most 1.5x (+5) the count after the last rebuild, else rebuilt and the solve redone).
    `--solver mumps` uses MUMPS LU (refactored every step) on both sides.

Timed per step: assembly (Jacobian + residual into the existing PETSc matrix/vector) and
the linear solve. The first residual norm of both sides is printed: they agree to round-off
when the two discretisations are the same.

Usage (after scripts/setup-bench-deps and a build of bench_fluid_step):

    /usr/bin/python3 bench/compare_fenics_step.py --bench build-fluid/bench/bench_fluid_step

Prints a table and `RESULT fluid_compare ... ratio_step=...` (sortflow / FEniCS; < 1 means
sortflow is faster).
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time


def run_sortflow(args, prefix):
    cmd = [args.bench, "--size", str(args.size), "--steps", str(args.steps),
           "--warmup", str(args.warmup), "--export-mesh", prefix]
    if args.solver == "mumps":
        cmd += ["-fluid_ksp_type", "preonly", "-fluid_pc_type", "lu",
                "-fluid_pc_factor_mat_solver_type", "mumps"]
    print("sortflow:", " ".join(cmd), flush=True)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    res = {}
    rows = []
    for line in out.splitlines():
        m = re.match(r"\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(\d+)\s+(\d+)\s+(\S+)", line)
        if m:
            rows.append(dict(step=int(m[1]), step_s=float(m[2]), asm_s=float(m[3]),
                             solve_s=float(m[4]), ksp=int(m[6]), res0=float(m[7]),
                             warm="warm-up" in line))
        if line.startswith("RESULT fluid_step"):
            for kv in line.split()[2:]:
                k, v = kv.split("=")
                res[k] = float(v)
    return rows, res, out


def fenics_side(args, prefix):
    import dolfin as df
    import ufl

    df.set_log_level(df.LogLevel.WARNING)
    df.parameters["form_compiler"]["cpp_optimize"] = True
    df.parameters["form_compiler"]["cpp_optimize_flags"] = "-O3"
    df.parameters["form_compiler"]["optimize"] = True

    t0 = time.perf_counter()
    mesh = df.Mesh(prefix + ".xml")
    # facet markers from the exported groups (sorted vertex triples -> group id)
    groups = {"bottom": 1, "top": 2, "walls": 3}
    facet_group = {}
    with open(prefix + "_facets.txt") as f:
        for line in f:
            name, a, b, c = line.split()
            facet_group[tuple(sorted((int(a), int(b), int(c))))] = groups[name]
    markers = df.MeshFunction("size_t", mesh, 2, 0)
    mesh.init(2, 3)
    n_marked = 0
    for facet in df.facets(mesh):
        if not facet.exterior():
            continue
        key = tuple(sorted(int(v) for v in facet.entities(0)))
        g = facet_group.get(key, 0)
        markers[facet] = g
        n_marked += g > 0
    t_mesh = time.perf_counter() - t0

    rho, mu, dt = 1000.0, 1e-3, 1e-3
    nu = mu / rho
    g = df.Constant((0.0, -9.81, 0.0))
    u_in = df.Constant((0.0, 0.28, 0.0))  # superficial velocity imposed on the bottom
    c_inflow, c_wall = 100.0, 1000.0

    P1v = df.VectorElement("P", mesh.ufl_cell(), 1)
    P1 = df.FiniteElement("P", mesh.ufl_cell(), 1)
    W = df.FunctionSpace(mesh, df.MixedElement([P1v, P1]))
    wsol = df.Function(W)   # state (u, p)
    wold = df.Function(W)   # previous level
    u, p = ufl.split(wsol)
    u_n, _ = ufl.split(wold)
    w, q = df.TestFunctions(W)

    n = df.FacetNormal(mesh)
    vol = df.CellVolume(mesh)
    h = (6.0 * vol / df.pi) ** (1.0 / 3.0)
    h_n = 3.0 * vol / df.FacetArea(mesh)
    dx2 = df.dx(metadata={"quadrature_degree": 2})
    dx1 = df.dx(metadata={"quadrature_degree": 1})  # the centroid: stabilisation
    ds = df.Measure("ds", domain=mesh, subdomain_data=markers, metadata={"quadrature_degree": 2})

    def D(v):
        return ufl.sym(ufl.grad(v))

    # Galerkin cell terms
    F = (rho * ufl.dot((u - u_n) / dt, w) * dx2
         - rho * ufl.inner(ufl.outer(u, u), ufl.grad(w)) * dx2
         + 2.0 * mu * ufl.inner(D(u), ufl.grad(w)) * dx2
         + ufl.dot(ufl.grad(p), w) * dx2
         - rho * ufl.dot(g, w) * dx2
         - ufl.dot(ufl.grad(q), u) * dx2)
    # stabilisation at the centroid
    speed2 = ufl.dot(u, u)
    speed = ufl.sqrt(speed2 + 1e-200)
    tau = (4.0 / dt ** 2 + 4.0 * speed2 / h ** 2 + (4.0 * nu / h ** 2) ** 2) ** (-0.5)
    re_h = speed * h / (2.0 * nu)
    tau_c = ufl.conditional(ufl.lt(re_h, 3.0), h ** 2 * speed2 / (12.0 * nu), 0.5 * h * speed)
    r = (rho * (u - u_n) / dt + rho * (ufl.grad(u) * u + u * ufl.div(u)) + ufl.grad(p)
         - rho * g)
    F += (tau * ufl.dot(ufl.grad(w) * u, r) * dx1
          + (tau / rho) * ufl.dot(ufl.grad(q), r) * dx1
          + rho * tau_c * ufl.div(w) * ufl.div(u) * dx1)

    # Nitsche walls/inflow: -w.(2 mu D(u) n) + mu/h_n [C_t (I - nn) + C_n nn](u - u_G).w, C_t = C_n
    def nitsche(ug, C, mark):
        return (-ufl.dot(w, 2.0 * mu * D(u) * n) + C * mu / h_n * ufl.dot(u - ug, w)) * ds(mark)

    zero = df.Constant((0.0, 0.0, 0.0))
    F += nitsche(zero, c_wall, 3)
    F += nitsche(u_in, c_inflow, 1)
    ugn = ufl.dot(u_in, n)
    ugn_pos = ufl.conditional(ufl.gt(ugn, 0.0), ugn, 0.0)
    ugn_neg = ufl.conditional(ufl.lt(ugn, 0.0), ugn, 0.0)
    F += (q * ugn + rho * ufl.dot(ugn_pos * u + ugn_neg * u_in, w)) * ds(1)
    # pressure top: p_ref = 0
    un = ufl.dot(u, n)
    un_pos = ufl.conditional(ufl.gt(un, 0.0), un, 0.0)
    F += ((0.0 - p) * ufl.dot(w, n) + q * un + rho * un_pos * ufl.dot(u, w)) * ds(2)
    J = df.derivative(F, wsol)

    t0 = time.perf_counter()
    Jform, Fform = df.Form(J), df.Form(F)  # JIT compile (cached in ~/.cache/fenics)
    t_jit = time.perf_counter() - t0

    A = df.PETScMatrix()
    b = df.PETScVector()
    df.assemble(Jform, tensor=A)
    df.assemble(Fform, tensor=b)

    solver = df.PETScKrylovSolver()
    ksp = solver.ksp()
    from petsc4py import PETSc
    if args.solver == "mumps":
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
    else:
        ksp.setType("gmres")
        ksp.setGMRESRestart(100)
        ksp.getPC().setType("ilu")
        ksp.setTolerances(rtol=1e-8, atol=1e-30, max_it=1000)
    ksp.setOperators(A.mat())
    ksp.setFromOptions()
    dxv = df.as_backend_type(b.copy())  # the Newton correction

    rows = []
    its_after_rebuild, have_pc = 0, False
    for k in range(args.warmup + args.steps):
        s0 = time.perf_counter()
        a0 = time.perf_counter()
        df.assemble(Jform, tensor=A)
        df.assemble(Fform, tensor=b)
        t_asm = time.perf_counter() - a0
        res0 = b.norm("l2")
        v0 = time.perf_counter()
        krylov = args.solver != "mumps"
        reuse = krylov and have_pc
        ksp.getPC().setReusePreconditioner(reuse)
        ksp.setOperators(A.mat())
        ksp.solve(b.vec(), dxv.vec())
        its = ksp.getIterationNumber()
        reason = ksp.getConvergedReason()
        if reuse and (reason <= 0 or its > 1.5 * its_after_rebuild + 5):
            ksp.getPC().setReusePreconditioner(False)
            ksp.setOperators(A.mat())
            its1 = its
            ksp.solve(b.vec(), dxv.vec())
            its_after_rebuild = ksp.getIterationNumber()
            its = its1 + its_after_rebuild
            reason = ksp.getConvergedReason()
        elif not reuse:
            its_after_rebuild = its
        have_pc = reason > 0
        t_solve = time.perf_counter() - v0
        wsol.vector().axpy(-1.0, dxv)
        wold.assign(wsol)
        t_step = time.perf_counter() - s0
        rows.append(dict(step=k + 1, step_s=t_step, asm_s=t_asm, solve_s=t_solve, ksp=its,
                         res0=res0, warm=k < args.warmup))
    info = dict(dofs=W.dim(), nodes=mesh.num_vertices(), tets=mesh.num_cells(), t_mesh=t_mesh,
                t_jit=t_jit, n_marked=n_marked, nnz=A.mat().getInfo()["nz_used"])
    return rows, info


def med(rows, key):
    vals = [r[key] for r in rows if not r["warm"]]
    return statistics.median(vals) if vals else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--bench", default=os.path.join(here, "..", "build-fluid", "bench",
                                                    "bench_fluid_step"))
    ap.add_argument("--size", type=float, default=0.015)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--solver", choices=["gmres-ilu", "mumps"], default="gmres-ilu")
    ap.add_argument("--mesh-prefix", default=None,
                    help="where the exported mesh goes (default: a temporary folder)")
    args = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="compare_fenics_")
    prefix = args.mesh_prefix or os.path.join(tmp, "jig_tank")
    s_rows, s_res, _ = run_sortflow(args, prefix)
    try:
        f_rows, info = fenics_side(args, prefix)
    except ImportError as e:
        print(f"compare_fenics_step: dolfin not importable ({e}); run scripts/setup-bench-deps "
              "and use /usr/bin/python3", file=sys.stderr)
        print(f"RESULT fluid_compare sortflow_step_s={s_res.get('step_s', float('nan')):.4f} "
              "fenics_step_s=nan ratio_step=nan")
        return 1

    print(f"\ncompare_fenics_step: jig tank, size {args.size} m, {info['nodes']} nodes, "
          f"{info['tets']} tets, dofs sortflow {int(s_res.get('dofs', 0))} / dolfin "
          f"{info['dofs']}, dolfin nnz {int(info['nnz'])}, boundary facets marked "
          f"{info['n_marked']}, solver {args.solver}, {args.warmup} warm-up + {args.steps} steps")
    print(f"  dolfin: mesh read {info['t_mesh']:.2f} s, form JIT {info['t_jit']:.2f} s")
    print(f"  {'step':>4} | {'sortflow step_s':>15} {'asm_s':>7} {'solve_s':>7} {'ksp':>4} "
          f"{'res0':>10} | {'dolfin step_s':>13} {'asm_s':>7} {'solve_s':>7} {'ksp':>4} "
          f"{'res0':>10}")
    for a, b in zip(s_rows, f_rows):
        print(f"  {a['step']:>4} | {a['step_s']:15.4f} {a['asm_s']:7.4f} {a['solve_s']:7.4f} "
              f"{a['ksp']:4d} {a['res0']:10.4e} | {b['step_s']:13.4f} {b['asm_s']:7.4f} "
              f"{b['solve_s']:7.4f} {b['ksp']:4d} {b['res0']:10.4e}"
              f"{'  (warm-up)' if a['warm'] else ''}")
    s_step, s_asm, s_solve = med(s_rows, "step_s"), med(s_rows, "asm_s"), med(s_rows, "solve_s")
    f_step, f_asm, f_solve = med(f_rows, "step_s"), med(f_rows, "asm_s"), med(f_rows, "solve_s")
    tets = info["tets"]
    print(f"  medians: sortflow step {s_step:.4f} s (assembly {s_asm:.4f}, solve {s_solve:.4f}); "
          f"dolfin step {f_step:.4f} s (assembly {f_asm:.4f}, solve {f_solve:.4f})")
    print(f"  assembly ns/tet: sortflow {s_asm / tets * 1e9:.0f}, dolfin {f_asm / tets * 1e9:.0f}")
    print(f"  first residual: sortflow {s_rows[0]['res0']:.6e}, dolfin {f_rows[0]['res0']:.6e} "
          f"(relative difference {abs(s_rows[0]['res0'] - f_rows[0]['res0']) / f_rows[0]['res0']:.1e})")
    print(f"RESULT fluid_compare tets={tets} dofs={info['dofs']} solver={args.solver} "
          f"sortflow_step_s={s_step:.4f} fenics_step_s={f_step:.4f} "
          f"sortflow_assembly_s={s_asm:.4f} fenics_assembly_s={f_asm:.4f} "
          f"sortflow_solve_s={s_solve:.4f} fenics_solve_s={f_solve:.4f} "
          f"ratio_step={s_step / f_step:.3f} ratio_assembly={s_asm / f_asm:.3f} "
          f"ratio_solve={s_solve / f_solve:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
