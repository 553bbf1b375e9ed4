#!/usr/bin/env python3
"""Plots of a jig run (docs/CASES.md §1): composition curves, density ratios, energies, speed maps.

Usage: plot_jig.py RUN_DIR [--measured PROFILE.csv] [--cycles 0,5,10,20]

Reads what the jig runner writes into RUN_DIR:
  layers.csv          cycle, t, layer_bottom, layer_top, x_L, x_L_mass, n_L, n_H
  jig_timeseries.csv  t, rho_sup, rho_int, rho_ext, ratio, ke_light, ke_heavy, ...
                      (ratio = rho_int/rho_ext; below 1 the central column is lighter than the
                      rest: the light grains gather in the centre; above 1 along the walls)
  metrics.csv         key, value: r, the time mean of ratio (r < 1: light grains in the central
                      column, r > 1: along the walls), rho_sup_final, ...
  speed_map.csv       x, z, V_light, V_heavy (time-averaged, smoothed)
and writes composition.png, rho_sup.png, int_ext.png, kinetic_energy.png, speed_map.png.
With --measured (CSV with columns height, x_L) it also prints and stores the Pearson
correlation of the last cycle's profile with the measurement (pearson.csv).
"""
import argparse
import csv
import math
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        rows = [row for row in r]
    return {k: np.array([float(row[k]) if row[k] not in ("", "nan") else math.nan for row in rows]) for k in r.fieldnames}


def composition(run, cycles_wanted):
    d = read(run / "layers.csv")
    cycles = sorted(set(int(c) for c in d["cycle"]))
    if cycles_wanted:
        chosen = [c for c in cycles if c in cycles_wanted]
    else:
        step = max(1, len(cycles) // 5)
        chosen = cycles[::step]
        if cycles[-1] not in chosen:
            chosen.append(cycles[-1])
    fig, axes = plt.subplots(1, 2, figsize=(9, 5), sharey=True)
    cmap = plt.get_cmap("viridis")
    for k, c in enumerate(chosen):
        m = d["cycle"] == c
        mid = 0.5 * (d["layer_bottom"][m] + d["layer_top"][m])
        col = cmap(k / max(1, len(chosen) - 1))
        axes[0].plot(d["x_L"][m], mid * 100, "o-", color=col, label=f"cycle {c}")
        axes[1].plot(d["x_L_mass"][m], mid * 100, "s--", color=col, label=f"cycle {c}")
    axes[0].set_xlabel("light number fraction x_L (count)")
    axes[1].set_xlabel("light fraction from masses")
    axes[0].set_ylabel("height (cm)")
    for ax in axes:
        ax.set_xlim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("layer-averaged composition after each cycle")
    fig.tight_layout()
    fig.savefig(run / "composition.png", dpi=120)
    plt.close(fig)
    return d


def metric(run, key):
    """A value of metrics.csv (key,value rows), NaN if absent."""
    try:
        with open(run / "metrics.csv", newline="") as f:
            return next((float(r["value"]) for r in csv.DictReader(f) if r["key"] == key), math.nan)
    except (OSError, ValueError):
        return math.nan


def timeseries(run):
    d = read(run / "jig_timeseries.csv")
    t = d["t"]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, d["rho_sup"], lw=1.2)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("mean density of the upper half (kg/m³)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(run / "rho_sup.png", dpi=120)
    plt.close(fig)

    # The ratio's direction (docs/CASES.md §1.3): light grains gathered in the central column
    # make the centre lighter, ratio < 1; light grains risen along the walls, ratio > 1.
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, d["ratio"], lw=1.2, label="ρ_int / ρ_ext")
    ax.axhline(1.0, color="k", lw=0.8)
    r = metric(run, "r")
    if math.isfinite(r):
        ax.axhline(r, color="C1", lw=0.8, ls="--", label=f"r = ⟨ρ_int/ρ_ext⟩ = {r:.3f}")
    ax.text(0.01, 0.02, "< 1: light grains gather in the central column", transform=ax.transAxes, fontsize=8)
    ax.text(0.01, 0.95, "> 1: light grains rise along the walls", transform=ax.transAxes, fontsize=8, va="top")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("ρ_int / ρ_ext  (< 1: light grains in the centre)")
    ax.legend(fontsize=8, loc="center right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(run / "int_ext.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(t, np.maximum(d["ke_light"], 1e-12), label="light")
    ax.semilogy(t, np.maximum(d["ke_heavy"], 1e-12), label="heavy")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("kinetic energy (J)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(run / "kinetic_energy.png", dpi=120)
    plt.close(fig)


def speed_map(run):
    p = run / "speed_map.csv"
    if not p.exists():
        return
    d = read(p)
    xs, zs = np.unique(d["x"]), np.unique(d["z"])
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, key, name in zip(axes, ("V_light", "V_heavy"), ("light", "heavy")):
        v = d[key].reshape(len(xs), len(zs))
        im = ax.pcolormesh(xs * 100, zs * 100, v.T, shading="auto")
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("z (cm)")
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle("time-averaged smoothed grain speed × volume")
    fig.tight_layout()
    fig.savefig(run / "speed_map.png", dpi=120)
    plt.close(fig)


def pearson_with(run, layers, measured):
    m = read(pathlib.Path(measured))
    last = int(np.nanmax(layers["cycle"]))
    sel = layers["cycle"] == last
    sim = []
    for h in m["height"]:
        inside = sel & (layers["layer_bottom"] <= h) & (h < layers["layer_top"])
        sim.append(layers["x_L"][inside][0] if inside.any() else math.nan)
    sim = np.array(sim)
    ok = np.isfinite(sim) & np.isfinite(m["x_L"])
    r = float(np.corrcoef(sim[ok], m["x_L"][ok])[0, 1]) if ok.sum() >= 2 else math.nan
    with open(run / "pearson.csv", "w") as f:
        f.write("cycle,pearson\n%d,%.6f\n" % (last, r))
    print(f"Pearson correlation with {measured} (cycle {last}): {r:.4f}")
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--measured")
    ap.add_argument("--cycles", default="")
    a = ap.parse_args()
    run = pathlib.Path(a.run)
    wanted = [int(c) for c in a.cycles.split(",") if c.strip()]
    layers = composition(run, wanted)
    timeseries(run)
    speed_map(run)
    if a.measured:
        pearson_with(run, layers, a.measured)
    for p in ("composition.png", "rho_sup.png", "int_ext.png", "kinetic_energy.png", "speed_map.png"):
        if (run / p).exists():
            print(f"plot: {run / p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
