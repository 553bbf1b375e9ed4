#!/usr/bin/env python3
"""Plot every CSV time series of a sortflow run folder as a PNG beside it.

Usage: plot_run.py RUN_DIR

Each CSV written by a run has a header line and its first column is the abscissa
(usually the simulated time t). One PNG per CSV, one panel per group of columns
(at most 6 panels, the remaining columns are skipped with a note). Case-specific plots
(composition curves, sorting rates) have their own scripts in post/.
"""
import csv
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        return None, None
    header = rows[0]
    data = []
    for r in rows[1:]:
        try:
            data.append([float(x) for x in r])
        except ValueError:
            continue
    if not data:
        return None, None
    return header, np.array(data)


def plot_csv(path):
    header, data = read_csv(path)
    if header is None or data.shape[1] < 2:
        return None
    cols = list(range(1, data.shape[1]))
    panels = cols[:6]
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 1.8 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, c in zip(axes[:, 0], panels):
        ax.plot(data[:, 0], data[:, c], lw=1.2)
        ax.set_ylabel(header[c], fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(header[0])
    title = path.stem
    if len(cols) > len(panels):
        title += f"  (first {len(panels)} of {len(cols)} columns)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = path.with_suffix(".png")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    run = pathlib.Path(sys.argv[1])
    made = [plot_csv(p) for p in sorted(run.glob("*.csv"))]
    for m in made:
        if m:
            print(f"plot: {m}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
