#!/usr/bin/env python3
"""Summary plots of a sweep folder written by `sortflow sweep`.

Usage: plot_sweep.py SWEEP_DIR [--metric r] [--x KEY]

* <metric>_vs_<key>.png: the metric (default r, the time-integrated ρ_int/ρ_ext) against each
  varied numeric key, mean over the deposits (seeds) with the min–max spread as error bars;
* rho_sup.png: ρ̄_sup(t) of every variant (from each variant's jig_timeseries.csv);
* composition_final.png: the last cycle's composition curve of every variant;
* a belt_sorter sweep (its summary has the sorter's transport metrics, no r):
  sorter_vs_<key>.png, four panels against each varied numeric key: the mean mass flow at the
  belt end (g/s), the lateral spread σ of the crossings (mm), the mean minimal neighbour
  distance at the belt end (mm) and the mean x velocity at the belt end (m/s), mean over the
  seeds with the min–max spread as error bars.
"""
import argparse
import collections
import csv
import math
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FIXED = {"variant", "status", "exit_code", "wall_s", "case.seed"}


def fnum(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


# belt_sorter: (summary column, axis label, scale) of the transport metrics (metrics.csv)
SORTER = [("mass_flow_mean_g_s", "mass flow at the belt end (g/s)", 1.0),
          ("lateral_std_m", "lateral spread σ (mm)", 1e3),
          ("neighbour_distance_mean_m", "mean neighbour distance (mm)", 1e3),
          ("stream_vx_mean", "belt-end speed v_x (m/s)", 1.0)]


def draw(ax, rows, varied, key, metric, label_y, scale=1.0):
    """metric (times scale) against key, one line per combination of the other varied keys:
    the mean over the seeds with the min–max spread as error bars."""
    groups = collections.defaultdict(list)
    for r in rows:
        if r["status"] != "ok":
            continue
        others = tuple((k, r[k]) for k in varied if k != key)
        groups[others].append((fnum(r[key]), scale * fnum(r.get(metric))))
    xs = np.array([])
    for others, pts in groups.items():
        by_x = collections.defaultdict(list)
        for x, y in pts:
            if math.isfinite(x) and math.isfinite(y):
                by_x[x].append(y)
        if not by_x:
            continue
        xs = np.array(sorted(by_x))
        mean = np.array([np.mean(by_x[x]) for x in xs])
        lo = mean - np.array([np.min(by_x[x]) for x in xs])
        hi = np.array([np.max(by_x[x]) for x in xs]) - mean
        label = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in others) or None
        ax.errorbar(xs, mean, yerr=[lo, hi], fmt="o-", capsize=3, label=label)
    if len(xs) > 2 and xs.min() > 0 and xs.max() / xs.min() > 100:
        ax.set_xscale("log")
    ax.set_xlabel(key)
    ax.set_ylabel(label_y)
    ax.grid(alpha=0.3)
    if any(o for o in groups):
        ax.legend(fontsize=7)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("sweep")
    ap.add_argument("--metric", default="r")
    ap.add_argument("--x", default="")
    a = ap.parse_args()
    root = pathlib.Path(a.sweep)
    with open(root / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print("empty summary")
        return 1
    cols = list(rows[0].keys())
    status_i = cols.index("status")
    varied = [c for c in cols[1:status_i] if c not in FIXED]
    made = []
    sorter = a.metric not in cols and all(m in cols for m, _, _ in SORTER)
    for key in ([a.x] if a.x else varied):
        if sorter:
            fig, axes = plt.subplots(2, 2, figsize=(9, 6.5))
            for ax, (m, label, scale) in zip(axes.flat, SORTER):
                draw(ax, rows, varied, key, m, label, scale)
            fig.tight_layout()
            out = root / f"sorter_vs_{key.split('.')[-1]}.png"
            fig.savefig(out, dpi=120)
            plt.close(fig)
            made.append(out)
            continue
        if a.metric not in cols:
            break
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        draw(ax, rows, varied, key, a.metric, a.metric)
        fig.tight_layout()
        out = root / f"{a.metric}_vs_{key.split('.')[-1]}.png"
        fig.savefig(out, dpi=120)
        plt.close(fig)
        made.append(out)

    fig, ax = plt.subplots(figsize=(7, 4.2))
    fig2, ax2 = plt.subplots(figsize=(5, 5))
    any_ts = any_layers = False
    for r in rows:
        vdir = root / r["variant"]
        ts = vdir / "jig_timeseries.csv"
        if ts.exists():
            d = np.genfromtxt(ts, delimiter=",", names=True)
            if d.size > 1:
                ax.plot(d["t"], d["rho_sup"], lw=1, label=r["variant"])
                any_ts = True
        ly = vdir / "layers.csv"
        if ly.exists():
            d = np.genfromtxt(ly, delimiter=",", names=True)
            if d.size > 1:
                last = d["cycle"] == np.nanmax(d["cycle"])
                ax2.plot(d["x_L"][last], 50 * (d["layer_bottom"][last] + d["layer_top"][last]), "o-", lw=1, label=r["variant"])
                any_layers = True
    if any_ts:
        ax.set_xlabel("t (s)")
        ax.set_ylabel("ρ̄_sup (kg/m³)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(root / "rho_sup.png", dpi=120)
        made.append(root / "rho_sup.png")
    if any_layers:
        ax2.set_xlabel("x_L (last cycle)")
        ax2.set_ylabel("height (cm)")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=6)
        fig2.tight_layout()
        fig2.savefig(root / "composition_final.png", dpi=120)
        made.append(root / "composition_final.png")
    plt.close("all")
    for m in made:
        print(f"plot: {m}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
