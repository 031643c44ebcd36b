#!/usr/bin/python3
"""A hidden mechanism's own effect on the proof's beads, free of the seed-to-seed scatter
(docs/diagnosis-proof.md, "Are the one-size sets identifiable?").

Each proof truth `proof-truth-T` has a paired baseline `proof-paired-baseline-T`: the same seeds
(so the same prepared beads), protocol and simulated speed, without the mechanism. For every bead
the script takes ln(F_truth / F_baseline) at the strains of the curve grid in [0.1, 0.5] and
reports, per real rate and over all rates: the mean over the beads of the bead's mean log ratio
(the mechanism's effect), its standard error, and beside it the seed-to-seed standard deviation
of ln F of the baseline beads at the same strains (what a recording set must see the effect
through). With n recordings per rate, a uniform effect e is at z = e / (s / sqrt(n)) in one
rate's mean. For a relaxation truth (a hold after the loading) it reports instead, per bead
pair, ln F(t0) with / without (the force at the start of the hold) and the fraction each keeps
over the hold, F(end) / F(t0).

  /usr/bin/python3 scripts/paired_effect.py [--db PATH] [--format json] TRUTH...
  /usr/bin/python3 scripts/paired_effect.py --pair WITH WITHOUT [--pair ...]
"""
import argparse
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STRAINS = (0.1, 0.5)


def jobs(args, campaign):
    out = subprocess.run([args.bin + "/tetragel", "query", "jobs", "--campaign", campaign,
                          "--db", args.db, "--format", "json"], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit("tetragel query jobs --campaign %s: %s" % (campaign, out.stderr.strip()))
    rows = json.loads(out.stdout)["rows"]
    missing = [r for r in rows if r["state"] != "done"]
    if missing:
        sys.exit("%s: %d of %d jobs not done (run the campaign first)" % (
            campaign, len(missing), len(rows)))
    return {(r["rate_mm_s"], r["seed"]): r["result_path"] for r in rows}


def log_force(path):
    with h5py.File(path, "r") as f:
        strain = f["curve/strain"][()]
        force = f["curve/force"][()]
    keep = (strain >= STRAINS[0] - 1e-9) & (strain <= STRAINS[1] + 1e-9) & (force > 0)
    return strain[keep], np.log(force[keep])


def hold(path):
    """F at the start of the hold and F(end) / F(start) (the last phase of /series)."""
    with h5py.File(path, "r") as f:
        phase = f["series/phase"][()]
        force = f["series/force"][()]
    if phase.max() == phase.min():
        return None
    h = np.where(phase == phase.max())[0]
    return float(force[h[0]]), float(force[h[-1]] / force[h[0]])


def hold_effect(truth, mech, base, common):
    rows = []
    for rate in sorted({r for r, _ in common}):
        pairs = [(hold(mech[k]), hold(base[k])) for k in common if k[0] == rate]
        pairs = [(m, b) for m, b in pairs if m and b]
        f0 = np.array([math.log(m[0] / b[0]) for m, b in pairs])
        keep_m = np.array([m[1] for m, _ in pairs])
        keep_b = np.array([b[1] for _, b in pairs])
        rows.append({"rate_mm_s": rate, "beads": len(pairs),
                     "log_f0_ratio": float(f0.mean()),
                     "log_f0_ratio_se": float(f0.std(ddof=1) / math.sqrt(f0.size)),
                     "kept_with": float(keep_m.mean()), "kept_without": float(keep_b.mean()),
                     "kept_difference_se": float((keep_m - keep_b).std(ddof=1) /
                                                 math.sqrt(keep_m.size))})
    return {"truth": truth, "hold": True, "rates": rows}


def effect(args, truth, with_campaign=None, without_campaign=None):
    mech = jobs(args, with_campaign or "proof-truth-" + truth)
    base = jobs(args, without_campaign or "proof-paired-baseline-" + truth)
    # A quasi-static baseline run at one speed stands for every rate: pair by seed alone.
    if len({r for r, _ in base}) == 1 and len({r for r, _ in mech}) > 1:
        by_seed = {seed: path for (_, seed), path in base.items()}
        base = {(rate, seed): by_seed[seed] for rate, seed in mech if seed in by_seed}
    common = sorted(set(mech) & set(base))
    if not common:
        sys.exit("%s: no bead in both campaigns" % truth)
    if hold(mech[common[0]]):
        return hold_effect(truth, mech, base, common)
    per_rate = {}
    for rate, seed in common:
        s_m, lm = log_force(mech[(rate, seed)])
        s_b, lb = log_force(base[(rate, seed)])
        grid = np.intersect1d(np.round(s_m, 6), np.round(s_b, 6))
        if grid.size == 0:
            continue
        pick = lambda s, l: l[np.isin(np.round(s, 6), grid)]
        per_rate.setdefault(rate, []).append((float(np.mean(pick(s_m, lm) - pick(s_b, lb))),
                                              pick(s_b, lb)))
    rows = []
    for rate in sorted(per_rate):
        ratios = np.array([r for r, _ in per_rate[rate]])
        lbs = [lb for _, lb in per_rate[rate]]
        n = min(len(l) for l in lbs)
        scatter = float(np.mean(np.std(np.array([l[:n] for l in lbs]), axis=0, ddof=1)))
        rows.append({"rate_mm_s": rate, "beads": int(ratios.size),
                     "effect": float(ratios.mean()),
                     "se": float(ratios.std(ddof=1) / math.sqrt(ratios.size)),
                     "bead_to_bead": float(np.std(ratios, ddof=1)),
                     "baseline_s_lnF": scatter})
    allr = np.concatenate([[r for r, _ in per_rate[k]] for k in per_rate])
    return {"truth": truth, "rates": rows, "effect": float(allr.mean()),
            "se": float(allr.std(ddof=1) / math.sqrt(allr.size)), "beads": int(allr.size),
            "baseline_s_lnF": float(np.mean([r["baseline_s_lnF"] for r in rows]))}


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("truths", nargs="*", help="proof truths T with a paired baseline")
    parser.add_argument("--pair", nargs=2, action="append", default=[],
                        metavar=("WITH", "WITHOUT"),
                        help="any two campaigns of the same seeds, with and without a mechanism "
                             "(a baseline at one speed is paired with every rate by seed)")
    parser.add_argument("--db", default=os.path.join(ROOT, "results/proof/tetragel.db"))
    parser.add_argument("--bin", default=os.path.join(ROOT, "build/bin"))
    parser.add_argument("--format", default="table", choices=["table", "json"])
    args = parser.parse_args()
    if not args.truths and not args.pair:
        parser.error("give proof truths or --pair WITH WITHOUT")
    results = [effect(args, t) for t in args.truths]
    results += [effect(args, w, w, wo) for w, wo in args.pair]
    if args.format == "json":
        json.dump(results, sys.stdout, indent=1)
        print()
        return
    holds = [r for r in results if r.get("hold")]
    curves = [r for r in results if not r.get("hold")]
    if holds:
        markdown(["truth (hold)", "rate [mm/s]", "beads", "ln F(t0) with / without +- se",
                  "F(end)/F(t0) with", "without", "difference se"],
                 [[r["truth"], "%g" % w["rate_mm_s"], str(w["beads"]),
                   "%+.3f +- %.3f" % (w["log_f0_ratio"], w["log_f0_ratio_se"]),
                   "%.3f" % w["kept_with"], "%.3f" % w["kept_without"],
                   "%.3f" % w["kept_difference_se"]] for r in holds for w in r["rates"]])
    if curves:
        rows = []
        for r in curves:
            rows += [[r["truth"], "%g" % w["rate_mm_s"], str(w["beads"]),
                      "%+.3f +- %.3f" % (w["effect"], w["se"]), "%.3f" % w["bead_to_bead"],
                      "%.3f" % w["baseline_s_lnF"]] for w in r["rates"]]
            rows.append([r["truth"], "all", str(r["beads"]),
                         "%+.3f +- %.3f" % (r["effect"], r["se"]), "",
                         "%.3f" % r["baseline_s_lnF"]])
        markdown(["truth", "rate [mm/s]", "beads", "effect: mean ln(F_with / F_without) +- se",
                  "bead-to-bead s of the effect", "baseline s of ln F"], rows)


def markdown(header, rows):
    """A Markdown table, then a blank line."""
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print()

if __name__ == "__main__":
    main()
