#!/usr/bin/python3
"""Figures of a calibration or validation campaign from the data file `tetragel plot` writes
(the JSON of `tetragel query calibration|validation`, with the curves on the strain grid).

  calibration  left: objective of every point by iteration (failed points marked), best so far;
               right: the best point's mean force-strain curve against the target
  validation   one panel per rate: the simulated mean curve against the recordings' replicate
               mean, with the RMSLE of the window in the title (the paper's Fig. 5 / Table 3b)

  /usr/bin/python3 scripts/plot_calibration.py --data results/C/calibration.png.json --out C.png
"""
import argparse
import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def values(strain, curve):
    xs, ys = [], []
    for x, y in zip(strain, curve or []):
        if y is not None:
            xs.append(x)
            ys.append(y)
    return xs, ys


def calibration(doc, out):
    fig, (conv, fit) = plt.subplots(1, 2, figsize=(11, 4.2))
    for p in doc["points"]:
        x = p["iteration"]
        if p["objective"] is None:
            conv.plot([x], [0], "x", color="tab:red", ms=5)
        else:
            conv.plot([x], [p["objective"]], "o", color="tab:blue", ms=3, alpha=0.6)
    its = [i["iteration"] for i in doc["iterations"]]
    best = [i["best_so_far"] for i in doc["iterations"]]
    if its:
        conv.plot(its, best, "-", color="black", label="best so far")
    conv.set_xlabel("iteration (0: screening)")
    conv.set_ylabel("objective (RMSLE, %s)" % doc["objective"]["form"])
    conv.set_title("calibration '%s': %s" % (doc["campaign"], doc["stage"]))
    conv.legend(loc="upper right")
    targets = doc.get("target_curves") or []
    if len(targets) > 1:
        # A target at several rates: each rate's target and best curve in one colour.
        best = {b["rate_mm_s"]: b for b in doc.get("best_curves") or []}
        for i, t in enumerate(targets):
            colour = "C%d" % i
            xs, ys = values(doc["strain"], t["force"])
            fit.plot(xs, ys, "-", color=colour, lw=2.2, alpha=0.45,
                     label="target %g mm/s" % t["rate_mm_s"])
            b = best.get(t["rate_mm_s"])
            if b:
                xs, ys = values(doc["strain"], b["force"])
                rmsle = b.get("rmsle")
                fit.plot(xs, ys, "--", color=colour,
                         label="best %g mm/s%s" % (t["rate_mm_s"], "" if rmsle is None
                                                  else ", RMSLE %.3g" % rmsle))
    else:
        xs, ys = values(doc["strain"], doc.get("target_curve"))
        fit.plot(xs, ys, "-", color="black", label="target")
        if doc.get("best_curve"):
            xs, ys = values(doc["strain"], doc["best_curve"])
            fit.plot(xs, ys, "-", color="tab:blue",
                     label="best, RMSLE %.3g" % doc["best"]["objective"])
    lo, hi = doc["objective"]["window"]
    fit.axvspan(lo, hi, color="0.92", zorder=0)
    fit.set_xlabel("strain")
    fit.set_ylabel("force [N]")
    fit.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def validation(doc, out):
    rows = doc["rows"]
    n = max(1, len(rows))
    cols = min(3, n)
    fig, axes = plt.subplots(math.ceil(n / cols), cols, figsize=(4.2 * cols, 3.6 * math.ceil(n / cols)),
                             squeeze=False)
    for ax, r in zip(axes.flat, rows):
        xs, ys = values(doc["strain"], r.get("recorded_curve"))
        ax.plot(xs, ys, "-", color="black", label="recordings (mean)")
        xs, ys = values(doc["strain"], r.get("simulated_curve"))
        ax.plot(xs, ys, "-", color="tab:blue", label="simulation (mean of %d)" % r["realisations"])
        lo, hi = doc["window"]
        ax.axvspan(lo, hi, color="0.92", zorder=0)
        title = "%g mm/s" % r["rate_mm_s"]
        if r.get("rmsle_log1p") is not None:
            title += ": RMSLE %.3g" % r["rmsle_log1p"]
        ax.set_title(title)
        ax.set_xlabel("strain")
        ax.set_ylabel("force [N]")
        ax.legend(loc="upper left", fontsize=8)
    for ax in list(axes.flat)[len(rows):]:
        ax.axis("off")
    fig.suptitle("validation '%s' against '%s'" % (doc["campaign"], doc["recordings"]))
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    with open(args.data) as f:
        doc = json.load(f)
    if doc["table"] == "calibration":
        calibration(doc, args.out)
    else:
        validation(doc, args.out)


if __name__ == "__main__":
    main()
