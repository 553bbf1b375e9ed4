#!/usr/bin/env python3
"""Plots of a belt_sorter run (docs/CASES.md, belt_sorter): trajectories, lateral distribution,
mass flow.

Usage: plot_belt_sorter.py RUN_DIR

Reads what the belt_sorter runner writes into RUN_DIR:
  tracks.csv      t, id, class, x, y, z every output interval (classes.csv: the class names)
  lateral.csv     y_lo, y_hi, count, fraction, normal_fraction (the fitted normal distribution)
  mass_flow.csv   t_start, t_end, n, mass_flow (g/s at the detection line)
  metrics.csv     key, value (the averages; mass_flow_mean_g_s, lateral_mean_m, lateral_std_m)
  case.resolved.toml  the machine's dimensions
and writes trajectories.png (side view x-z, coloured by class, with the belt, slide and
splitter), lateral.png (histogram with its normal fit) and mass_flow.png.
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


def main():
    run = pathlib.Path(sys.argv[1])
    c = case(run)
    m = {r["key"]: float(r["value"]) for r in csv.DictReader(open(run / "metrics.csv"))} \
        if (run / "metrics.csv").exists() else {}
    trajectories(run, c)
    lateral(run, m)
    mass_flow(run, m)
    print("wrote %s" % ", ".join(str(run / f) for f in ("trajectories.png", "lateral.png", "mass_flow.png")))


if __name__ == "__main__":
    main()
