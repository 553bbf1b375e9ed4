#!/usr/bin/env python3
"""System tests of the belt sorter (case.kind = "belt_sorter") on its real demo case file.

demo:  cases/belt_sorter/demo.toml run in full (4 s, 3 s of feed at 20 g/s): the output files
       exist; the mass ledger balances at every output (counts exactly, masses to 1e-9 of the
       fed mass: the CSV's 10 digits); the fed mass is the set rate x 3 s to within one grain;
       the grains reach the belt end at about belt speed and fly into the accept bin; `sortflow
       post` writes its plots.
sweep: `sortflow sweep demo.toml --vary belt.speed=1.1,1.3,1.5 --jobs 2` (1.5 s each, 1 s of feed):
       three rows in summary.csv with the sorter's metrics; the grains reach the belt end at
       about each belt speed; `sortflow post` of the sweep plots the transport metrics against the
       speed (sorter_vs_speed.png).
vibrating: cases/belt_sorter/demo_vibrating.toml (a 40 g batch on a vibrating feeder, 4 s): the
       ledger balances, the batch is fed to within one grain, grains reach the accept bin.
bad:   bad input is refused with exit 2 naming the key and the line, before computing.

Usage: test_belt_sorter.py SORTFLOW_EXE SOURCE_DIR OUT_DIR demo|sweep|vibrating|bad
"""
import csv
import math
import pathlib
import shutil
import subprocess
import sys

EXE, SRC, OUT, WHAT = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]), sys.argv[4]
DEMO = SRC / "cases" / "belt_sorter" / "demo.toml"
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, timeout=900):
    p = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    print(p.stdout[-2500:], p.stderr[-2500:])
    return p


def rows(name, folder=OUT):
    with open(folder / name) as f:
        return list(csv.DictReader(f))


def metrics(folder=OUT):
    return {r["key"]: float(r["value"]) for r in rows("metrics.csv", folder)}


def demo():
    shutil.rmtree(OUT, ignore_errors=True)
    p = run([EXE, "run", str(DEMO), "--quiet", "--out", str(OUT)])
    check(p.returncode == 0, "demo run exits 0")
    if p.returncode != 0:
        return
    for f in ["grains.xdmf", "grains.h5", "obstacles.xdmf", "obstacles.h5", "machine.vtk", "stream.csv", "bins.csv", "ledger.csv", "mass_flow.csv",
              "lateral.csv", "neighbour.csv", "sections.csv", "tracks.csv", "metrics.csv", "case.resolved.toml"]:
        check((OUT / f).exists(), f"{f} written")
    m = metrics()
    # Mass conservation at every output: fed = in machine + accept + reject + missing.
    ledger = rows("ledger.csv")
    check(len(ledger) > 100, f"a ledger row per output ({len(ledger)})")
    bad_n = [r["t"] for r in ledger if int(float(r["fed_n"])) != sum(int(float(r[k])) for k in
                                                                      ("machine_n", "accept_n", "reject_n", "missing_n"))]
    check(not bad_n, f"counts balance at every output (failing at {bad_n[:3]})")
    fed_g = float(ledger[-1]["fed_g"])
    worst = max(abs(float(r["fed_g"]) - sum(float(r[k]) for k in ("machine_g", "accept_g", "reject_g", "missing_g")))
                for r in ledger)
    check(worst <= 1e-9 * fed_g, f"masses balance at every output: worst {worst:.2e} g of {fed_g:.4g} g")
    # The feed: 20 g/s for 3 s. The feed owes less than one grain after every step, so the
    # fed mass falls short of 60 g by less than the largest grain: 2565 kg/m^3, 8 mm: 0.69 g,
    # 1.15 % of 60 g.
    check(abs(m["fed_g"] / 60.0 - 1) < 0.0115, f"fed {m['fed_g']:.4g} g of the set 60 g (within one grain, 1.15 %)")
    # Both classes 50:50 by mass, to within one grain of the class's 30 g (2.3 %).
    cls = {}
    for r in rows("bins.csv"):
        cls[int(float(r["class"]))] = cls.get(int(float(r["class"])), 0) + float(r["mass"])
    check(len(cls) == 2 and all(abs(v / (0.5 * sum(cls.values())) - 1) < 0.023 for v in cls.values()),
          f"the classes' masses {cls} are 50:50 to within one grain")
    # Side walls, slide and belt keep the grains: all of them reach the belt end, none is missing.
    check(m["stream_n"] == m["fed_n"], f"every fed grain crosses the detection line ({m['stream_n']:.0f} of "
                                       f"{m['fed_n']:.0f})")
    check(m["missing_n"] == 0, f"no grain missing ({m['missing_n']:.0f})")
    # About belt speed V at the belt end. A sphere rolling down the slide's ~0.09 m drop arrives
    # at sqrt(10/7 g h) = 1.1 m/s, u0 ~ 0.9 m/s along x, spinning forward (omega r ~ 1.1 m/s);
    # once its slip on the belt stops it rolls at V + 5/7 (u0 - V) + 2/7 omega r (angular momentum
    # about the contact point) = 2/7 V + 0.96 m/s: 1.16 V, 1.02 V, 0.92 V at V = 1.1, 1.3, 1.5 m/s,
    # and the rolling resistance then drives it towards V. So |vx - V| < 0.16 V at every speed
    # of the range, for the mean and for each grain but those a collision has just kicked (90 %).
    # (A first bound, 0.84 V < vx < 1.05 V, failed at V = 1.1 m/s with 1.16 m/s: it had left out
    # the spin the slide gives.)
    V = 1.3
    vx = sorted(float(r["vx"]) for r in rows("stream.csv"))
    check(abs(m["stream_vx_mean"] - V) < 0.16 * V, f"mean x velocity at the belt end {m['stream_vx_mean']:.4g} m/s "
                                                    f"within 16 % of {V}")
    inside = sum(abs(v - V) < 0.16 * V for v in vx) / len(vx)
    check(inside > 0.9, f"{100 * inside:.0f} % of the grains at the belt end within 16 % of V (> 90 %)")
    # Ballistic flight: at >= 0.84 V = 1.09 m/s a grain leaving the head end at z ~ r needs
    # sqrt(2 x 0.155 / 9.81) = 0.178 s to fall to the splitter's edge (-0.15 m) and covers
    # >= 0.19 m in it, beyond the splitter at 0.15 m: every grain lands in the far (accept) bin.
    check(m["accept_n"] == m["fed_n"] and m["reject_n"] == 0, f"every grain in the accept bin "
                                                             f"({m['accept_n']:.0f}, reject {m['reject_n']:.0f})")
    # The mass flow at the belt end over [1, 3] s (the stream established, before the feed stops)
    # is the fed rate: 20 g/s to within the grains crossing in or out of the window's ends
    # (~7 grains of 0.3 g in 40 g: 5 %).
    check(abs(m["mass_flow_mean_g_s"] / 20 - 1) < 0.05, f"mass flow at the belt end {m['mass_flow_mean_g_s']:.4g} g/s "
                                                         "(20 within 5 %)")
    lat = rows("lateral.csv")
    check(len(lat) == 20 and sum(int(float(r["count"])) for r in lat) == int(m["lateral_n"]),
          "20 lateral bins holding every crossing")
    check(all(math.isfinite(m[k]) for k in ["lateral_std_m", "neighbour_distance_mean_m", "v_section_1",
                                            "v_section_4"]), "finite lateral, neighbour and section metrics")
    p = run([EXE, "post", str(OUT)])
    check(p.returncode == 0, "sortflow post exits 0")
    for f in ["trajectories.png", "lateral.png", "mass_flow.png"]:
        check((OUT / f).exists(), f"post wrote {f}")


def sweep():
    shutil.rmtree(OUT, ignore_errors=True)
    short = ["--set", "time.end=1.5", "--set", "feed.t_end=1.0", "--set", "metrics.average_start=0.5", "--set",
             "metrics.average_end=1.5"]
    p = run([EXE, "sweep", str(DEMO), "--vary", "belt.speed=1.1,1.3,1.5", "--jobs", "2", "--out", str(OUT)] + short)
    check(p.returncode == 0, "sweep exits 0")
    s = rows("summary.csv") if (OUT / "summary.csv").exists() else []
    check(len(s) == 3, f"three rows in the summary ({len(s)})")
    for r in s:
        check(r["status"] == "ok" and float(r["fed_g"]) > 0 and "stream_vx_mean" in r,
              f"{r['variant']}: ok, fed {r.get('fed_g')} g, the sorter's metrics in the summary")
        # The demo's bound (within 16 % of V, see there), at each speed.
        V, vx = float(r["belt.speed"]), float(r.get("stream_vx_mean", "nan"))
        check(abs(vx - V) < 0.16 * V, f"{r['variant']}: mean x velocity at the belt end {vx:.4g} m/s within 16 % "
                                      f"of {V}")
    # `sortflow post` of the sweep folder runs post/plot_sweep.py: the sorter's four transport
    # metrics against the swept belt speed.
    p = run([EXE, "post", str(OUT)])
    check(p.returncode == 0, "sortflow post of the sweep exits 0")
    check((OUT / "sorter_vs_speed.png").exists(), "post wrote sorter_vs_speed.png")


def vibrating():
    shutil.rmtree(OUT, ignore_errors=True)
    p = run([EXE, "run", str(SRC / "cases" / "belt_sorter" / "demo_vibrating.toml"), "--quiet", "--out", str(OUT)])
    check(p.returncode == 0, "vibrating demo exits 0")
    if p.returncode != 0:
        return
    m = metrics()
    ledger = rows("ledger.csv")
    bad_n = [r["t"] for r in ledger if int(float(r["fed_n"])) != sum(int(float(r[k])) for k in
                                                                      ("machine_n", "accept_n", "reject_n", "missing_n"))]
    check(not bad_n, f"counts balance at every output (failing at {bad_n[:3]})")
    # The batch is placed at t = 0 to within one grain (0.69 g of 40 g: 1.7 %) if it fits.
    check(abs(m["fed_g"] / 40.0 - 1) < 0.0175, f"batch fed: {m['fed_g']:.4g} g of 40 g (within one grain)")
    # The lifted container lets the batch out, the plate conveys it: some of it reaches the
    # accept bin within 4 s and nothing is lost on the way.
    check(m["accept_n"] > 0.25 * m["fed_n"], f"{m['accept_n']:.0f} of {m['fed_n']:.0f} grains in the accept bin")
    check(m["missing_n"] == 0, f"no grain missing ({m['missing_n']:.0f})")


def bad():
    cases = [("belt.length=0", "belt.length"), ("splitter.distance=2.0", "splitter.distance"),
             ("classes.brick.mass_fraction=0.6", "mass_fraction"), ("classes.brick.material=clay", "clay"),
             ("classes.brick.shape=lump", "classes.brick.shape"), ("splitter.height=0.1", "splitter.height")]
    for override, key in cases:
        p = run([EXE, "check", str(DEMO), "--set", override], timeout=60)
        check(p.returncode == 2 and key in p.stderr, f"--set {override}: exit 2 naming {key} (got {p.returncode})")
    # In a file: the message names it and the line of the key.
    OUT.mkdir(parents=True, exist_ok=True)
    text = DEMO.read_text().replace("mass_fraction = 0.5", "mass_fraction = 0.4")
    (OUT / "bad.toml").write_text(text)
    lines = text.splitlines()
    k = lines.index("[classes.brick]")
    line = k + lines[k:].index("mass_fraction = 0.4") + 1  # 1-based: the last class's fraction
    p = run([EXE, "check", str(OUT / "bad.toml")], timeout=60)
    check(p.returncode == 2 and f"bad.toml:{line})" in p.stderr and "sum to 0.8" in p.stderr,
          f"in a file: exit 2 naming the sum, the file and line {line}")


{"demo": demo, "sweep": sweep, "vibrating": vibrating, "bad": bad}[WHAT]()
if failures:
    sys.exit("%d check(s) failed" % len(failures))
