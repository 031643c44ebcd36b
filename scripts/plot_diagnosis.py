#!/usr/bin/python3
"""The overlays of a diagnosis report (issue 8 §3, Show): one panel per held-out cell
(protocol x rate, and batch where the set has batches) and one per compared hold, from the
overlays.json that `tetragel diagnose --report DIR` writes beside report.json.

Each panel: the recordings' mean force-strain curve with the range of its replicates (grey), the
model without a mechanism (the baseline: ensemble mean +- one standard deviation, blue) and the
named mechanism's held-out prediction (red: fitted without this cell). The validation table's
strain window is shaded; the title gives the cell's RMSLE (log ratio) before -> after and the
scatter floor an exact model would still show. A hold's panel: F(t)/F(t0) against the time
since the hold's start (log axis), the recordings' mean and range and the model's, with the
final ratio's comparison in the title. A cycle's panel (the compared unloading branches): F / F_peak
against strain for both branches (loading thin, unloading thick), the recordings' mean and the
model's, the recordings' unloading range shaded, with the loss ratio's comparison in the title.

  /usr/bin/python3 scripts/plot_diagnosis.py --data REPORT/overlays.json --out REPORT/overlays.png
"""
import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def series(curve, key):
    xs, ys = [], []
    for p in curve:
        y = p.get(key)
        if y is not None and y > 0.0:
            xs.append(p["strain"])
            ys.append(y)
    return xs, ys


def band(curve, lo_key, hi_key, mean_key=None, sd_key=None):
    xs, lo, hi = [], [], []
    for p in curve:
        if mean_key:
            m, s = p.get(mean_key), p.get(sd_key)
            if m is None or s is None:
                continue
            a, b = m - s, m + s
        else:
            a, b = p.get(lo_key), p.get(hi_key)
            if a is None or b is None:
                continue
        if b <= 0.0:
            continue
        xs.append(p["strain"])
        lo.append(max(a, 1e-3 * b))
        hi.append(b)
    return xs, lo, hi


def number(x, digits=3):
    return "–" if x is None else "%.*g" % (digits, x)


def several(sizes):
    """More than one bead size among these diameters [mm] (more than 5 % apart)."""
    return bool(sizes) and max(sizes) > 1.05 * min(sizes)


def phase_title(head, entry, sized, label, comparison):
    """A hold's or cycle's title: what it is, its model bead's size when the panels are of
    several sizes, and a metric's comparison (model, recordings, z)."""
    title = head
    if sized and entry.get("model_bead_size_mm"):
        title += ", d %.2f mm" % entry["model_bead_size_mm"]
    if comparison:
        title += "\n%s: model %s, recordings %s (z %s)" % (
            label, number(comparison.get("simulated"), 2), number(comparison.get("recorded"), 2),
            number(comparison.get("z"), 2))
    return title


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", required=True, help="overlays.json of a diagnosis report")
    parser.add_argument("--out", required=True, help="PNG to write")
    args = parser.parse_args()
    with open(args.data) as f:
        doc = json.load(f)
    cells = doc["cells"]
    holds = doc.get("holds") or []
    cycles = doc.get("cycles") or []
    if not cells and not holds and not cycles:
        raise SystemExit("%s: no held-out cell, hold or cycle to draw" % args.data)
    # Several bead sizes (each cell's mean diameter, more than 5 % apart): each title says its size.
    sizes = [c["diameter_mm"] for c in cells if c.get("diameter_mm")]
    several_sizes = several(sizes)
    # Size classes: diameters within 5 % of a class's first are one size.
    classes = []
    for d in sorted(sizes):
        if not classes or d > 1.05 * classes[-1]:
            classes.append(d)

    def row_key(c):
        size = ""
        if several_sizes and c.get("diameter_mm"):
            size = max(k for k in classes if k <= c["diameter_mm"] * 1.0000001)
        return (c["protocol"], c.get("batch") or "", size)

    rows = []
    for c in cells:
        key = row_key(c)
        if key not in rows:
            rows.append(key)
    rates = sorted({c["rate_mm_s"] for c in cells} | {h["rate_mm_s"] for h in holds} |
                   {c["rate_mm_s"] for c in cycles})
    # Holds in rows of their own below the cells, then the cycles; several at one rate (bead
    # sizes, models) take one row each.
    hold_rows = max([sum(1 for h in holds if h["rate_mm_s"] == r) for r in rates] + [0])
    cycle_rows = max([sum(1 for c in cycles if c["rate_mm_s"] == r) for r in rates] + [0])
    ncols = len(rates)
    nrows = len(rows) + hold_rows + cycle_rows
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.1 * ncols + 0.6, 2.7 * nrows + 0.9),
                             squeeze=False)
    for ax in axes.flat:
        ax.set_visible(False)
    shown = doc["mechanism"]
    after_label = "%s (held out)" % shown if shown not in (None, "none") else None
    lo, hi = doc["rmsle_window"]
    for c in cells:
        r = rows.index(row_key(c))
        k = rates.index(c["rate_mm_s"])
        ax = axes[r][k]
        ax.set_visible(True)
        curve = c["curve"]
        ax.axvspan(lo, hi, color="0.93", zorder=0)
        xs, a, b = band(curve, "recorded_min_n", "recorded_max_n")
        if xs:
            ax.fill_between(xs, [1e3 * v for v in a], [1e3 * v for v in b], color="0.75",
                            alpha=0.7, lw=0, label="recordings, range (n = %d)" % c["replicates"])
        xs, a, b = band(curve, None, None, "before_n", "before_sd_n")
        if xs:
            ax.fill_between(xs, [1e3 * v for v in a], [1e3 * v for v in b], color="tab:blue",
                            alpha=0.15, lw=0, label="model ± s")
        xs, ys = series(curve, "recorded_n")
        ax.plot(xs, [1e3 * v for v in ys], "-", color="black", lw=1.6, label="recordings, mean")
        xs, ys = series(curve, "before_n")
        ax.plot(xs, [1e3 * v for v in ys], "--", color="tab:blue", lw=1.3,
                label="model, no mechanism")
        if after_label:
            xs, ys = series(curve, "after_n")
            ax.plot(xs, [1e3 * v for v in ys], "-", color="tab:red", lw=1.3, label=after_label)
        ax.set_yscale("log")
        title = "%s %g mm/s" % (c["protocol"], c["rate_mm_s"])
        if c.get("batch"):
            title += ", %s" % c["batch"]
        if several_sizes and c.get("diameter_mm"):
            title += ", d %.2f mm" % c["diameter_mm"]
        title += "\nRMSLE %s → %s (floor %s)" % (number(c.get("before_relative")),
                                                 number(c.get("after_relative")),
                                                 number(c.get("floor_relative")))
        ax.set_title(title, fontsize=8.5)
        ax.tick_params(labelsize=7.5)
        if k == 0:
            ax.set_ylabel("force [mN]", fontsize=8.5)
        if r == len(rows) - 1:
            ax.set_xlabel("strain", fontsize=8.5)
    several_hold_sizes = several([h["model_bead_size_mm"] for h in holds
                                  if h.get("model_bead_size_mm")])
    placed = {}
    for h in holds:
        k = rates.index(h["rate_mm_s"])
        row = len(rows) + placed.get(k, 0)
        placed[k] = placed.get(k, 0) + 1
        ax = axes[row][k]
        ax.set_visible(True)
        curve = h["curve"]
        for side, colour, style, fill in (("recorded", "black", "-", "0.75"),
                                          ("simulated", "tab:blue", "--", "tab:blue")):
            pts = [p for p in curve if p.get(side) is not None]
            if not pts:
                continue
            ts = [p["time_s"] for p in pts]
            ax.fill_between(ts, [p[side + "_min"] for p in pts], [p[side + "_max"] for p in pts],
                            color=fill, alpha=0.7 if side == "recorded" else 0.15, lw=0)
            ax.plot(ts, [p[side] for p in pts], style, color=colour, lw=1.5 if side == "recorded"
                    else 1.3)
        ax.set_xscale("log")
        head = "hold at ε = %s after %g mm/s" % (number(h.get("strain"), 2), h["rate_mm_s"])
        ax.set_title(phase_title(head, h, several_hold_sizes, "F(t_c)/F(t0)",
                                 h.get("final_ratio")), fontsize=8.5)
        ax.tick_params(labelsize=7.5)
        ax.set_xlabel("time since the hold's start [s]", fontsize=8.5)
    several_cycle_sizes = several([c["model_bead_size_mm"] for c in cycles
                                   if c.get("model_bead_size_mm")])
    placed = {}
    for c in cycles:
        k = rates.index(c["rate_mm_s"])
        row = len(rows) + hold_rows + placed.get(k, 0)
        placed[k] = placed.get(k, 0) + 1
        ax = axes[row][k]
        ax.set_visible(True)
        curve = c["curve"]
        pts = [p for p in curve if p.get("recorded_unloading") is not None]
        if pts:
            ax.fill_between([p["strain"] for p in pts], [p["recorded_unloading_min"] for p in pts],
                            [p["recorded_unloading_max"] for p in pts], color="0.75", alpha=0.7,
                            lw=0)
        for side, colour, style in (("recorded", "black", "-"), ("simulated", "tab:blue", "--")):
            for branch, width in (("loading", 0.9), ("unloading", 1.6)):
                key = "%s_%s" % (side, branch)
                pts = [p for p in curve if p.get(key) is not None]
                ax.plot([p["strain"] for p in pts], [p[key] for p in pts], style, color=colour,
                        lw=width)
        head = "cycle to ε = %s at %g mm/s" % (number(c.get("strain"), 2), c["rate_mm_s"])
        ax.set_title(phase_title(head, c, several_cycle_sizes, "loss ratio", c.get("loss_ratio")),
                     fontsize=8.5)
        ax.tick_params(labelsize=7.5)
        ax.set_xlabel("strain (loading thin, unloading thick)", fontsize=8.5)
    for row in range(len(rows), nrows):
        visible = [ax for ax in axes[row] if ax.get_visible()]
        if visible:
            visible[0].set_ylabel("F(t) / F(t0)" if row < len(rows) + hold_rows
                                  else "F / F_peak", fontsize=8.5)
    first = next(ax for ax in axes.flat if ax.get_visible())
    handles, labels = first.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(5, len(labels)), fontsize=8,
               frameon=False)
    named = (doc["mechanism"] or "not named") + (
        "" if not doc.get("tied") else " (tied: %s)" % ", ".join(doc["tied"]))
    fig.suptitle("%s against %s: %s; held-out RMSLE over ε %g–%g (shaded)" %
                 (doc["campaign"], doc["recordings"], named, lo, hi), fontsize=9.5)
    fig.tight_layout(rect=(0, 0.06 if nrows > 1 else 0.1, 1, 0.95))
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
