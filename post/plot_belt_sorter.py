#!/usr/bin/env python3
"""Plots of a belt_sorter run (docs/CASES.md, belt_sorter): trajectories, lateral distribution,
mass flow and, with a valve bar, the sorting.

Usage: plot_belt_sorter.py RUN_DIR

Reads what the belt_sorter runner writes into RUN_DIR:
  tracks.csv      t, id, class, x, y, z every output interval (classes.csv: the class names)
  lateral.csv     y_lo, y_hi, count, fraction, normal_fraction (the fitted normal distribution)
  mass_flow.csv   t_start, t_end, n, mass_flow (g/s at the detection line)
  metrics.csv     key, value (the averages; mass_flow_mean_g_s, lateral_mean_m, lateral_std_m)
  case.resolved.toml  the machine's dimensions
  sorting.csv, particles.csv, valves.csv  (with a valve bar, valves.count > 0)
and writes trajectories.png (side view x-z, coloured by class, with the belt, slide and
splitter), lateral.png (histogram with its normal fit) and mass_flow.png; with a valve bar
also sorting.png (TNR, TPR, not-ejected and by-catch per prediction model) and
valve_windows.png (per model, a top view of the stream at the valve bar over a 0.25 s
stretch: time t along the transport -- at the bar, t maps to x = -u t in the stream's frame --
and y across; each valve opening a shaded box of its valve's span, each detected grain an
ellipse of its extents at its true crossing, coloured accept/reject, a thick black edge when
deflected).
"""
import csv
import math
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

try:
    import tomllib  # Python >= 3.11
except ImportError:  # pragma: no cover
    tomllib = None


def read(path):
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        rows = list(r)
    return {k: np.array([float(row[k]) if row[k] not in ("", "nan") else math.nan for row in rows]) for k in r.fieldnames}


def case(run):
    if tomllib is None:
        return {}
    with open(run / "case.resolved.toml", "rb") as f:
        return tomllib.load(f)


def machine_lines(ax, c):
    b, s, sp, bins = c.get("belt", {}), c.get("slide", {}), c.get("splitter", {}), c.get("bins", {})
    if not b:
        return
    L = b["length"]
    ax.plot([0, L], [0, 0], "k-", lw=2, label="belt")
    a = math.radians(s["angle"])
    x0 = s["end_x"] - s["length"] * math.cos(a)
    ax.plot([s["end_x"], x0], [s["drop"], s["drop"] + s["length"] * math.sin(a)], color="0.4", lw=2, label="slide")
    xs = L + sp["distance"]
    ax.plot([xs, xs], [bins["floor"], sp["height"]], color="0.2", lw=2, label="splitter")


def trajectories(run, c):
    d = read(run / "tracks.csv")
    names = [r["name"] for r in csv.DictReader(open(run / "classes.csv"))] if (run / "classes.csv").exists() else []
    fig, ax = plt.subplots(figsize=(9, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ids = d["id"].astype(int)
    order = np.lexsort((d["t"], ids))
    ids, x, z, cl = ids[order], d["x"][order], d["z"][order], d["class"][order].astype(int)
    starts = np.r_[0, np.nonzero(np.diff(ids))[0] + 1, len(ids)]
    shown = set()
    for a, b in zip(starts[:-1], starts[1:]):
        k = cl[a]
        label = (names[k] if k < len(names) else f"class {k}") if k not in shown else None
        shown.add(k)
        ax.plot(x[a:b], z[a:b], "-", color=colours[k % len(colours)], lw=0.5, alpha=0.5, label=label)
    machine_lines(ax, c)
    ax.set_xlabel("x along the belt (m)")
    ax.set_ylabel("z (m)")
    ax.set_aspect("equal")
    ax.set_title("side view: grain centres every output interval")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(run / "trajectories.png", dpi=130)
    plt.close(fig)


def lateral(run, m):
    d = read(run / "lateral.csv")
    fig, ax = plt.subplots(figsize=(6, 4))
    centre, width = 0.5 * (d["y_lo"] + d["y_hi"]), d["y_hi"] - d["y_lo"]
    ax.bar(1e3 * centre, d["fraction"], width=1e3 * width * 0.95, label="crossings")
    ax.plot(1e3 * centre, d["normal_fraction"], "r.-",
            label="normal fit: mean %.1f mm, std %.1f mm" % (1e3 * m.get("lateral_mean_m", math.nan),
                                                             1e3 * m.get("lateral_std_m", math.nan)))
    ax.set_xlabel("y across the belt (mm)")
    ax.set_ylabel("fraction of the grains")
    ax.set_title("lateral distribution before the belt end")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(run / "lateral.png", dpi=130)
    plt.close(fig)


def mass_flow(run, m):
    d = read(run / "mass_flow.csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.step(d["t_start"], d["mass_flow"], where="post", label="at the detection line")
    if math.isfinite(m.get("mass_flow_mean_g_s", math.nan)):
        ax.axhline(m["mass_flow_mean_g_s"], color="r", ls="--", label="window mean %.2f g/s" % m["mass_flow_mean_g_s"])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("mass flow (g/s)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(run / "mass_flow.png", dpi=130)
    plt.close(fig)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def sorting(run):
    t = read_rows(run / "sorting.csv")
    models = [r["model"] for r in t]
    keys = [("TNR", "TNR"), ("TPR", "TPR"), ("not_ejected", "not ejected"), ("by_catch", "by-catch")]
    fig, ax = plt.subplots(figsize=(7, 4))
    w = 0.8 / len(models)
    for j, r in enumerate(t):
        vals = [float(r[k]) if r[k] not in ("", "nan") else math.nan for k, _ in keys]
        ax.bar(np.arange(len(keys)) + (j - 0.5 * (len(models) - 1)) * w, vals, width=w, label=r["model"])
    ax.set_xticks(np.arange(len(keys)))
    ax.set_xticklabels([k for _, k in keys])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction")
    ax.set_title("sorting per prediction model (geometric ejection, the same stream)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(run / "sorting.png", dpi=130)
    plt.close(fig)


def valve_windows(run, c, span=0.25):
    from matplotlib.patches import Ellipse, Rectangle
    parts, valves = read_rows(run / "particles.csv"), read_rows(run / "valves.csv")
    models = list(dict.fromkeys(r["model"] for r in parts))
    if not models:
        return
    v = c.get("valves", {})
    n = int(v.get("count", 1))
    width = v.get("width", 0) or c.get("belt", {}).get("width", 0.16)
    pitch = width / n
    speed = c.get("belt", {}).get("speed", 1.3)
    tt = sorted(float(r["t_true"]) for r in parts if r["t_true"] not in ("", "nan"))
    if not tt:
        return
    t0 = tt[len(tt) // 2] - 0.5 * span
    fig, axes = plt.subplots(len(models), 1, figsize=(10, 2.6 * len(models)), sharex=True, squeeze=False)
    for ax, model in zip(axes[:, 0], models):
        for r in valves:
            if r["model"] != model:
                continue
            a, b = float(r["t_on"]), float(r["t_off"])
            if b < t0 or a > t0 + span:
                continue
            y = float(r["y_centre"])
            ax.add_patch(Rectangle((a, 1e3 * (y - 0.5 * pitch)), b - a, 1e3 * pitch, color="tab:orange", alpha=0.35,
                                   lw=0))
        for r in parts:
            if r["model"] != model or r["t_true"] in ("", "nan"):
                continue
            t = float(r["t_true"])
            if t < t0 or t > t0 + span:
                continue
            rej = r["reject"] == "1"
            ax.add_patch(Ellipse((t, 1e3 * float(r["y_true"])), float(r["extent_along"]) / speed,
                                 1e3 * float(r["extent_across"]), facecolor="tab:red" if rej else "tab:green",
                                 edgecolor="k", lw=1.5 if r["deflected"] == "1" else 0.0, alpha=0.8))
        ax.set_xlim(t0, t0 + span)
        ax.set_ylim(-500 * width, 500 * width)
        ax.set_ylabel("y (mm)")
        ax.set_title(f"{model}: valve openings (orange) over the grains at the bar "
                     "(red reject, green accept, black edge: deflected)", fontsize=9)
    axes[-1, 0].set_xlabel("t at the valve bar (s)")
    fig.tight_layout()
    fig.savefig(run / "valve_windows.png", dpi=130)
    plt.close(fig)


def main():
    run = pathlib.Path(sys.argv[1])
    c = case(run)
    m = {r["key"]: float(r["value"]) for r in csv.DictReader(open(run / "metrics.csv"))} \
        if (run / "metrics.csv").exists() else {}
    trajectories(run, c)
    lateral(run, m)
    mass_flow(run, m)
    written = ["trajectories.png", "lateral.png", "mass_flow.png"]
    if (run / "sorting.csv").exists():
        sorting(run)
        valve_windows(run, c)
        written += ["sorting.png", "valve_windows.png"]
    print("wrote %s" % ", ".join(str(run / f) for f in written))


if __name__ == "__main__":
    main()
