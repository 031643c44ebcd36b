#!/usr/bin/python3
"""The holds of Biot pore-fluid runs, measured for a size law (docs/mechanisms.md §2).

Usage: scripts/biot_holds.py --db results/proof-c/tetragel.db CAMPAIGN [CAMPAIGN ...]

For each done realisation of each campaign (a relaxation protocol with the Biot pore fluid), on
the real clock (simulated time x the run's time scale):
  kept     F(end) / F(t0) over the hold
  t50      the force's half-time (to half of its drop over the hold)
  T        the time of an exponential fitted to the whole hold
  T_late   the same fitted to the hold after t50 (the slowest mode)
  tp50, Tp the same two for the mean |p| over the rows
  inflow   the fluid that entered through the free surface over the hold [m^3] (the series
           pore_fluid_drained_volume counts what left), and the share of it in by t50
  |p|/|<p>| the mean |p| over the magnitude of the mean p at t0: 1 when the pressure is one
           bulk suction or excess, large when it is a pattern of opposite signs
  pattern  from the snapshots at 10 % and 30 % strain: the compaction increment
           phi(0.3) / phi(0.1) - 1 of every row within 0.6 of the bead's radius, with the
           solver's kernel (Wendland, support f (r_i + r_j), f = --range-factor): its mean, its
           sd, the distance at which its correlation first falls below zero, and the share of its
           variance that an axisymmetric quartic in (z, rho) explains
Then per campaign and rate: the mean and sd of the logs of the times, for comparing sizes
(t ~ d^2 gives the larger bead's logs 2 ln(d2 / d1) above the smaller's).
"""
import argparse
import json
import math
import pathlib
import subprocess
import sys

import h5py
import numpy as np
from scipy.optimize import curve_fit
from scipy.spatial import cKDTree

TETRAGEL = str(pathlib.Path(__file__).resolve().parents[1] / "build" / "bin" / "tetragel")


def done_jobs(db, campaign):
    out = subprocess.run([TETRAGEL, "query", "jobs", "--campaign", campaign, "--db", db,
                          "--format", "json"], capture_output=True, text=True, check=True)
    return [r for r in json.loads(out.stdout)["rows"] if r["state"] == "done"]


def half_time(t, y):
    target = y[-1] + 0.5 * (y[0] - y[-1])
    k = np.argmax(y <= target) if y[0] > y[-1] else np.argmax(y >= target)
    return t[k]


def exp_time(t, y):
    try:
        p, _ = curve_fit(lambda t, a, b, T: a + b * np.exp(-t / T), t, y,
                         p0=[y[-1], y[0] - y[-1], t[-1] / 5], maxfev=20000)
        return p[2] if p[2] > 0 else math.nan
    except RuntimeError:
        return math.nan


def volume_fraction(x, r, f):
    v = 4.0 / 3.0 * math.pi * r ** 3
    h = f * 2.0 * r.max()  # equal radii in these beads
    pairs = cKDTree(x).query_pairs(h, output_type="ndarray")
    q = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) / h
    w = 21.0 / (2.0 * math.pi * h ** 3) * (1.0 - q) ** 4 * (1.0 + 4.0 * q)
    phi = v * 21.0 / (2.0 * math.pi * h ** 3)
    np.add.at(phi, pairs[:, 0], v[pairs[:, 1]] * w)
    np.add.at(phi, pairs[:, 1], v[pairs[:, 0]] * w)
    return phi


def pattern(f, range_factor):
    x0, x1 = f["snapshots/0/position"][()], f["snapshots/1/position"][()]
    r = f["snapshots/0/radius"][()]
    d = volume_fraction(x1, r, range_factor) / volume_fraction(x0, r, range_factor) - 1.0
    c = x1.mean(axis=0)
    radius = np.linalg.norm(x1 - c, axis=1)
    inner = radius < 0.6 * radius.max()
    d, y = d[inner], x1[inner] - c
    dm = d - d.mean()
    pairs = cKDTree(y).query_pairs(radius.max(), output_type="ndarray")
    dist = np.linalg.norm(y[pairs[:, 0]] - y[pairs[:, 1]], axis=1)
    edges = np.linspace(0.0, radius.max(), 21)
    zero = math.nan
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (dist >= lo) & (dist < hi)
        if sel.sum() < 20:
            continue
        if np.mean(dm[pairs[sel, 0]] * dm[pairs[sel, 1]]) < 0.0:
            zero = 0.5 * (lo + hi)
            break
    z, rho2 = y[:, 2], y[:, 0] ** 2 + y[:, 1] ** 2
    a = np.vstack([np.ones_like(z), z ** 2, rho2, z ** 4, rho2 ** 2, z ** 2 * rho2]).T
    coef, *_ = np.linalg.lstsq(a, d, rcond=None)
    smooth = 1.0 - np.var(d - a @ coef) / np.var(d)
    return d.mean(), d.std(), zero, smooth


def measure(path, range_factor):
    with h5py.File(path) as f:
        s = f["series"]
        phase = s["phase"][()]
        hold = phase == phase.max()
        alpha = json.loads(f.attrs["config"]).get("time_scale", 1.0)
        t = (s["time"][()][hold] - s["time"][()][hold][0]) * alpha
        force = s["force"][()][hold]
        abs_p = s["pore_pressure_abs_mean"][()][hold]
        mean_p = s["pore_pressure_mean"][()][hold]
        drained = s["pore_fluid_drained_volume"][()][hold]
        inflow = drained[0] - drained  # the series counts what left
        row = {"kept": force[-1] / force[0], "t50": half_time(t, force), "T": exp_time(t, force)}
        k50 = np.argmax(t >= row["t50"])
        row["T_late"] = exp_time(t[k50:] - t[k50], force[k50:])
        row["tp50"] = half_time(t, abs_p)
        row["Tp"] = exp_time(t, abs_p)
        row["inflow"] = inflow[-1]
        row["inflow_by_t50"] = inflow[k50] / inflow[-1] if inflow[-1] != 0 else math.nan
        row["p_pattern"] = abs_p[0] / abs(mean_p[0]) if mean_p[0] != 0 else math.nan
        if "snapshots/1" in f:
            (row["dphi_mean"], row["dphi_sd"], row["corr_zero_mm"],
             row["smooth_share"]) = pattern(f, range_factor)
            row["corr_zero_mm"] *= 1e3
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--db", required=True, help="results database (SQLite)")
    ap.add_argument("--range-factor", type=float, default=2.5,
                    help="the runs' pressure_range_factor, for the compaction pattern")
    ap.add_argument("campaigns", nargs="+")
    args = ap.parse_args()
    times = ("t50", "T", "T_late", "tp50", "Tp")
    for campaign in args.campaigns:
        groups = {}
        for job in done_jobs(args.db, campaign):
            row = measure(job["result_path"], args.range_factor)
            groups.setdefault(job["rate_mm_s"], []).append(row)
            print(f"{campaign} {job['rate_mm_s']} mm/s seed {job['seed']}: " +
                  " ".join(f"{k} {v:.3g}" for k, v in row.items()))
        for rate, rows in sorted(groups.items()):
            parts = []
            for k in times:
                v = np.log([r[k] for r in rows if r[k] > 0 and math.isfinite(r[k])])
                sd = v.std(ddof=1) if len(v) > 1 else math.nan
                parts.append(f"ln {k} {v.mean():.2f} +- {sd:.2f}")
            print(f"{campaign} {rate} mm/s, {len(rows)} runs: " + "; ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
