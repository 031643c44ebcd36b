#!/usr/bin/python3
"""Plots of a campaign from the tetragel results database (docs/database.md).

  envelope    force against strain: every done realisation as a thin line, the ensemble mean,
              mean +- s as a band and min/max as dashed lines, one panel per rate (Fig. 4d)
  rate-sweep  force at one strain (mean +- s, min-max) against the compression rate (log axis)

Reads only the database (tables campaigns, campaign_jobs, jobs, result_curve, aggregate_*), so
it runs without tetragel:  /usr/bin/python3 scripts/plot_envelope.py --db results/tetragel.db \
    --campaign quickstart --out envelope.png
`tetragel plot` refreshes the aggregates first and then calls this script.
"""
import argparse
import math
import sqlite3
import sys

import matplotlib

matplotlib.use("Agg")  # files only; no display on a cluster node
import matplotlib.pyplot as plt  # noqa: E402


def campaign_id(db, name):
    row = db.execute("SELECT id FROM campaigns WHERE name = ?", (name,)).fetchone()
    if row is None:
        sys.exit(f"error: no campaign named '{name}' in the database")
    return row[0]


def groups(db, cid, rate=None):
    rows = db.execute(
        "SELECT id, param_set_id, rate_mm_s, protocol, n_jobs, n_done, n_failed, partial "
        "FROM aggregate_groups WHERE campaign_id = ? ORDER BY rate_mm_s, protocol, param_set_id",
        (cid,)).fetchall()
    if rate is not None:
        rows = [r for r in rows if abs(r[2] - rate) <= 1e-9]
    return rows


def realisations(db, cid, param_set_id, rate, protocol):
    """The done realisations' curves: {job_id: (strains, forces)}."""
    curves = {}
    for job, strain, force in db.execute(
            "SELECT c.job_id, c.strain, c.force FROM campaign_jobs cj "
            "JOIN jobs j ON j.job_id = cj.job_id JOIN result_curve c ON c.job_id = j.job_id "
            "WHERE cj.campaign_id = ? AND j.state = 'done' AND j.param_set_id = ? "
            "AND j.rate_mm_s = ? AND j.protocol = ? ORDER BY c.job_id, c.point",
            (cid, param_set_id, rate, protocol)):
        xs, ys = curves.setdefault(job, ([], []))
        xs.append(strain)
        ys.append(math.nan if force is None else force)
    return curves


def envelope(db, group_id):
    return db.execute(
        "SELECT strain, n, mean, s, min, max FROM aggregate_envelope WHERE group_id = ? "
        "ORDER BY point", (group_id,)).fetchall()


def nan(v):
    return math.nan if v is None else v


def title_of(name, g):
    _, _, rate, protocol, n_jobs, n_done, n_failed, partial = g
    text = f"{name}: {rate:g} mm/s {protocol}, {n_done} of {n_jobs} realisations"
    if n_failed:
        text += f", {n_failed} failed"
    if partial:
        text += " (PARTIAL)"
    return text


def plot_envelope(db, args, cid):
    selected = groups(db, cid, args.rate)
    if not selected:
        sys.exit("error: no aggregates to plot (no bead realisations at that rate?)")
    fig, axes = plt.subplots(len(selected), 1, figsize=(6.4, 4.2 * len(selected)), squeeze=False)
    for ax, g in zip(axes[:, 0], selected):
        for xs, ys in realisations(db, cid, g[1], g[2], g[3]).values():
            ax.plot(xs, ys, color="0.55", linewidth=0.6, alpha=0.8)
        env = envelope(db, g[0])
        strain = [e[0] for e in env]
        mean = [nan(e[2]) for e in env]
        s = [nan(e[3]) for e in env]
        lo = [m - d if not (math.isnan(m) or math.isnan(d)) else math.nan for m, d in zip(mean, s)]
        hi = [m + d if not (math.isnan(m) or math.isnan(d)) else math.nan for m, d in zip(mean, s)]
        ax.fill_between(strain, lo, hi, color="tab:blue", alpha=0.25, linewidth=0,
                        label="mean ± s")
        ax.plot(strain, [nan(e[4]) for e in env], "--", color="tab:blue", linewidth=0.8,
                label="min / max")
        ax.plot(strain, [nan(e[5]) for e in env], "--", color="tab:blue", linewidth=0.8)
        ax.plot(strain, mean, color="tab:blue", linewidth=1.8, label="mean")
        ax.plot([], [], color="0.55", linewidth=0.6, label="realisations")
        ax.set_xlabel("nominal strain ε")
        ax.set_ylabel("force F [N]")
        ax.set_title(title_of(args.campaign, g), fontsize=10)
        ax.set_xlim(0, max(strain) if strain else 0.6)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=150)


def interpolate(xs, ys, at):
    for i in range(1, len(xs)):
        if xs[i - 1] - 1e-9 <= at <= xs[i] + 1e-9:
            if abs(xs[i - 1] - at) <= 1e-9:
                return ys[i - 1]
            if abs(xs[i] - at) <= 1e-9:
                return ys[i]
            t = (at - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + t * (ys[i] - ys[i - 1])
    return math.nan


def plot_rate_sweep(db, args, cid):
    selected = groups(db, cid)
    if not selected:
        sys.exit("error: no aggregates to plot")
    rates, means, sds, mins, maxs, labels = [], [], [], [], [], []
    for g in selected:
        values = [interpolate(xs, ys, args.strain)
                  for xs, ys in realisations(db, cid, g[1], g[2], g[3]).values()]
        values = [v for v in values if not math.isnan(v)]
        if not values:
            continue
        m = sum(values) / len(values)
        s = math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else 0
        rates.append(g[2])
        means.append(m)
        sds.append(s)
        mins.append(min(values))
        maxs.append(max(values))
        labels.append(f"{len(values)}" + ("*" if g[7] else ""))
    if not rates:
        sys.exit(f"error: no realisation reached strain {args.strain}")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.errorbar(rates, means, yerr=sds, fmt="o-", capsize=3, color="tab:blue", label="mean ± s")
    ax.fill_between(rates, mins, maxs, color="tab:blue", alpha=0.15, linewidth=0, label="min–max")
    for r, m, label in zip(rates, means, labels):
        ax.annotate(f"n={label}", (r, m), textcoords="offset points", xytext=(4, -12), fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("compression rate [mm/s]")
    ax.set_ylabel(f"force at ε = {args.strain:g} [N]")
    ax.set_title(f"{args.campaign}: force at ε = {args.strain:g} against rate"
                 + (" (* partial)" if any(g[7] for g in selected) else ""), fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=150)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--db", required=True, help="results database (SQLite)")
    parser.add_argument("--campaign", required=True)
    parser.add_argument("--kind", choices=["envelope", "rate-sweep"], default="envelope")
    parser.add_argument("--rate", type=float, help="envelope: only this rate [mm/s]")
    parser.add_argument("--strain", type=float, default=0.3, help="rate-sweep: strain")
    parser.add_argument("--out", required=True, help="PNG file")
    args = parser.parse_args()
    db = sqlite3.connect(f"file:{args.db}?mode=ro", uri=True)
    cid = campaign_id(db, args.campaign)
    if args.kind == "envelope":
        plot_envelope(db, args, cid)
    else:
        plot_rate_sweep(db, args, cid)


if __name__ == "__main__":
    main()
