#!/usr/bin/python3
"""Force-strain plot of one or more bead result files (tetragel-solver run ... --out R.h5).

Usage: plot_curve.py OUT.png RESULT.h5 [RESULT.h5 ...]
Draws each realisation's loading curve (uniform strain grid) as a thin line, their mean as a thick
line, and the paper's exponential fit of the 3 mm/s experiment (Eq. 9) for reference. Prints
F at strain 0.2 / 0.4 / 0.5 per file.
"""
import json
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def main(argv):
    if len(argv) < 3:
        print(__doc__)
        return 2
    out, files = argv[1], argv[2:]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    curves = []
    print(f"{'file':40s} {'F(0.2) N':>10s} {'F(0.4) N':>10s} {'F(0.5) N':>10s}")
    for path in files:
        with h5py.File(path, "r") as f:
            e = f["curve/strain"][:]
            force = f["curve/force"][:]
            derived = json.loads(f.attrs["derived"])
        ax.plot(e, force, lw=0.8, alpha=0.6)
        curves.append((e, force))
        vals = [derived.get(f"force_at_{s}") for s in ("0.2", "0.4", "0.5")]
        fmt = lambda v: f"{v:10.4f}" if v is not None else f"{'-':>10s}"
        print(f"{path[-40:]:40s} {fmt(vals[0])} {fmt(vals[1])} {fmt(vals[2])}")
    n = min(len(c[0]) for c in curves)
    mean = np.nanmean(np.array([c[1][:n] for c in curves]), axis=0)
    ax.plot(curves[0][0][:n], mean, "k", lw=2, label=f"mean of {len(curves)} realisation(s)")
    grid = np.linspace(0.0, 0.6, 121)
    ax.plot(grid, 0.023 * np.exp(6.551 * grid), "r--", lw=1.2, label="experiment fit, 3 mm/s (paper Eq. 9)")
    ax.set_xlabel("strain ε [-]")
    ax.set_ylabel("force F [N]")
    ax.set_xlim(0, 0.6)
    ax.legend(frameon=False)
    ax.set_title("tetragel: bead force-strain")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"plot written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
