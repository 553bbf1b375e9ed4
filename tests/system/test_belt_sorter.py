#!/usr/bin/env python3
"""System tests of the belt sorter (case.kind = "belt_sorter") on its real demo case file.

demo:  cases/belt_sorter/demo.toml run in full (4 s, 3 s of feed at 20 g/s): the output files
       exist; the mass ledger balances at every output (counts exactly, masses to 1e-9 of the
       fed mass: the CSV's 10 digits); the fed mass is the set rate x 3 s to within one grain;
       the grains reach the belt end at about belt speed and fly into the accept bin; `sortflow
       post` writes its plots. Its sorting (a camera at the belt end, brick the reject class, 16
       valves 80 mm after the belt end, geometric ejection, the three prediction models on the
       one stream): the comparison table and the per-particle, valve and class files; checks
       from closed forms (the ideal model ejects every reject grain; line-scan's mean timing
       error is D |1/v_x - 1/V| over the stream's velocities; area-scan's errors are below
       line-scan's; the air consumption is the valve timelines' open time).
sweep: `sortflow sweep demo.toml --vary belt.speed=1.1,1.3,1.5 --jobs 2` (1.5 s each, 1 s of feed):
       three rows in summary.csv with the sorter's metrics; the grains reach the belt end at
       about each belt speed; `sortflow post` of the sweep plots the transport metrics against the
       speed (sorter_vs_speed.png).
vibrating: cases/belt_sorter/demo_vibrating.toml (a 40 g batch on a vibrating feeder, 4 s): the
       ledger balances, the batch is fed to within one grain, grains reach the accept bin.
bad:   bad input is refused with exit 2 naming the key and the line, before computing.
physical: the demo with the physical ejection: the coarse nozzle field of docs/CASES.md §2.7
       (about 3 s), 16 copies 30 mm above the belt's plane blowing down, switched by area_scan's
       windows: the ledger balances, the bins are the real ones, the grains the jets hit leave
       with a downward velocity gain of the size the jet's impulse allows.

Usage: test_belt_sorter.py SORTFLOW_EXE SOURCE_DIR OUT_DIR demo|sweep|vibrating|bad|physical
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
              "lateral.csv", "neighbour.csv", "sections.csv", "tracks.csv", "metrics.csv", "case.resolved.toml",
              "sorting.csv", "sorting_classes.csv", "particles.csv", "valves.csv"]:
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
    sorting(m, V)
    p = run([EXE, "post", str(OUT)])
    check(p.returncode == 0, "sortflow post exits 0")
    for f in ["trajectories.png", "lateral.png", "mass_flow.png", "sorting.png", "valve_windows.png"]:
        check((OUT / f).exists(), f"post wrote {f}")


def sorting(m, V):
    """The demo's sorting: brick (class 1) is the reject class; valves 80 mm after the belt end."""
    D = 0.08
    table = {r["model"]: r for r in rows("sorting.csv")}
    check(list(table) == ["line_scan", "area_scan", "ideal"], f"one row per model in sorting.csv ({list(table)})")
    stream = rows("stream.csv")
    n_brick = sum(int(float(r["class"])) == 1 for r in stream)
    for name, r in table.items():
        # The camera's line is the stream's (both at the belt end, the same crossing rule).
        check(int(r["n_detected"]) == len(stream) and int(r["n_reject"]) == n_brick,
              f"{name}: detects every grain of the stream ({r['n_detected']} of {len(stream)}), {n_brick} bricks")
        check(0.0 <= float(r["TNR"]) <= 1.0 and 0.0 <= float(r["TPR"]) <= 1.0, f"{name}: TNR {float(r['TNR']):.3f}, "
                                                                               f"TPR {float(r['TPR']):.3f}")
        check(f"tnr_{name}" in m and f"by_catch_{name}" in m, f"{name}: its rates in metrics.csv")
        # Air: the valves' open time summed over valves.csv's merged, disjoint openings.
        ops = [o for o in rows("valves.csv") if o["model"] == name]
        air = sum(float(o["t_off"]) - float(o["t_on"]) for o in ops)
        # (the CSVs' 10 digits: each t_on, t_off < 4 s to 5e-10 s, so n openings sum to n 1e-9 s)
        err = abs(air - float(r["air_nozzle_s"]))
        check(err <= len(ops) * 1e-9 + 1e-9 * air, f"{name}: air {air:.4g} nozzle-s = valves.csv's (off by {err:.1e})")
        by_valve = {}
        for o in ops:
            by_valve.setdefault(o["valve"], []).append((float(o["t_on"]), float(o["t_off"])))
        overlap = [v for v, iv in by_valve.items() if any(a[1] >= b[0] for a, b in zip(sorted(iv), sorted(iv)[1:]))]
        check(not overlap, f"{name}: each valve's openings are merged (disjoint; overlapping at valves {overlap[:3]})")
    # The ideal model's window is centred on the true crossing (t_true, y_true) and covers the
    # valve holding y_true; at t_true the centre is on the bar, inside that valve's zone, and the
    # valve is open (the 2 ms delay is far shorter than the ~60 ms flight from the camera): every
    # reject grain reaching the bar is ejected.
    ideal = table["ideal"]
    check(float(ideal["not_ejected"]) == 0.0 and float(ideal["t_error_mean_abs"]) == 0.0,
          f"ideal: no reject grain left ({ideal['not_ejected']}), no prediction error")
    # Line-scan's timing error is the flight time's: D/v_x - D/V for a grain flying at v_x (its x
    # speed is constant in free flight), so its mean |error| is D |1/v_x - 1/V| over the stream's
    # v_x at the belt end, but for the grains a collision in flight changes (a few of 200: 10 %).
    line, area = table["line_scan"], table["area_scan"]
    expect = sum(abs(D / float(r["vx"]) - D / V) for r in stream) / len(stream)
    check(abs(float(line["t_error_mean_abs"]) / expect - 1) < 0.1,
          f"line_scan: mean timing error {1e3 * float(line['t_error_mean_abs']):.3f} ms, D|1/vx - 1/V| gives "
          f"{1e3 * expect:.3f} ms (10 %)")
    # Area-scan measures v_x and v_y over the last 30 mm of the belt and predicts ballistic flight:
    # its errors come only from collisions and from the speed changing on the belt's last 30 mm,
    # far below line-scan's, which ignores both the speed spread and the cross motion.
    check(float(area["t_error_mean_abs"]) < 0.2 * float(line["t_error_mean_abs"]) and
          float(area["y_error_mean_abs"]) < 0.5 * float(line["y_error_mean_abs"]),
          f"area_scan's mean errors ({1e3 * float(area['t_error_mean_abs']):.3f} ms, "
          f"{1e3 * float(area['y_error_mean_abs']):.3f} mm) below line_scan's "
          f"({1e3 * float(line['t_error_mean_abs']):.3f} ms, {1e3 * float(line['y_error_mean_abs']):.3f} mm)")
    parts = [r for r in rows("particles.csv") if r["model"] == "ideal"]
    check(len(parts) == len(stream) and all(r["bin"] in ("0", "1") for r in parts),
          f"particles.csv: a row per detected grain and model, each in a bin")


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
             ("classes.brick.shape=lump", "classes.brick.shape"), ("splitter.height=0.1", "splitter.height"),
             ("valves.count=-1", "valves.count"), ('detection.reject=["clay"]', "detection.reject"),
             ('prediction.models=["psychic"]', "prediction.models"), ("valves.distance=0.7", "valves.distance"),
             ("detection.offset=0.1", "valves.distance"), ("ejection.zone_length=0", "ejection.zone_length"),
             ("valves.min_duration=-0.001", "valves.min_duration"), ("ejection.kind=physical", "ejection.field")]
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


def physical():
    shutil.rmtree(OUT, ignore_errors=True)
    p = run([EXE, "run", str(SRC / "cases" / "examples" / "nozzle_jet.toml"), "--quiet", "--out", str(OUT / "jet"),
             "--set", "mesh.parameters.h=0.2", "--set", "mesh.parameters.far=10", "--set", "time.pseudo_growth=1.2",
             "--set", "time.dt_max=1e-3", "--set", "time.end=0.02"])
    field = OUT / "jet" / "jet_field.h5"
    check(p.returncode == 0 and field.exists(), "the coarse nozzle field exported")
    if not field.exists():
        return
    run_dir = OUT / "run"
    p = run([EXE, "run", str(DEMO), "--quiet", "--out", str(run_dir), "--set", "ejection.kind=physical", "--set",
             f"ejection.field={field}", "--set", "ejection.nozzle_z=0.03", "--set", "ejection.axis=[0.0, 0.0, -1.0]"])
    check(p.returncode == 0, "physical demo exits 0")
    if p.returncode != 0:
        return
    m = metrics(run_dir)
    ledger = rows("ledger.csv", run_dir)
    bad_n = [r["t"] for r in ledger if int(float(r["fed_n"])) != sum(int(float(r[k])) for k in
                                                                      ("machine_n", "accept_n", "reject_n", "missing_n"))]
    check(not bad_n, f"counts balance at every output (failing at {bad_n[:3]})")
    table = rows("sorting.csv", run_dir)
    check([r["model"] for r in table] == ["area_scan"], "one row: the model driving the jets")
    # The bins are the machine's: TN + FN (grains in the reject bin) is the machine's reject count.
    r = table[0]
    check(int(r["TN"]) + int(r["FN"]) == int(m["reject_n"]), f"TN + FN = the reject bin's {m['reject_n']:.0f}")
    # The grains the jets hit (their centre in an open valve's zone) against the others, by their
    # vertical velocity when they reach a bin. The free flight gives both the same (the
    # geometric demo: -1.75 m/s for each class). A jet pointing down adds to the hit grains'
    # downward velocity: the jet_deflection case's 5 mm beech sphere gains 1.67 m/s crossing the
    # axis 50 mm from the nozzle at 2.1 m/s; a 6 mm brick grain (5.3 times the mass, 1.44 times
    # the area) crossing ~45 mm from the nozzle at 1.25 m/s (1.7 times the exposure) gains at
    # most ~1.67 x 1.44 x 1.7 / 5.3 = 0.77 m/s, and less off the axis and while its valve is
    # shut: a gain in (0.05, 1.0) m/s. Still air slows every grain alike by ~0.01 m/s.
    parts = {x["id"]: x for x in rows("particles.csv", run_dir)}
    hit, free = [], []
    for b in rows("bins.csv", run_dir):
        pid = str(int(float(b["id"])))
        if pid in parts:
            (hit if parts[pid]["deflected"] == "1" else free).append(float(b["vz"]))
    bins = {str(int(float(b["id"]))): str(int(float(b["bin"]))) for b in rows("bins.csv", run_dir)}
    wrong = [i for i, x in parts.items() if bins.get(i, "2") != x["bin"]]
    check(not wrong, f"particles.csv's bins are the machine's (bins.csv; differing for ids {wrong[:3]})")
    check(len(hit) > 0 and len(free) > 0, f"{len(hit)} grains hit, {len(free)} not")
    if hit and free:
        gain = sum(free) / len(free) - sum(hit) / len(hit)
        check(0.05 < gain < 1.0, f"the jets add {gain:.3f} m/s downward to the grains they hit (0.05 to 1.0)")


{"demo": demo, "sweep": sweep, "vibrating": vibrating, "bad": bad, "physical": physical}[WHAT]()
if failures:
    sys.exit("%d check(s) failed" % len(failures))
