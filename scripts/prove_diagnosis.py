#!/usr/bin/python3
"""The diagnosis proof (issue 8 section 4; docs/diagnosis-proof.md).

Recording sets are synthesised by `tetragel synth --truth campaign` from solver runs with one
hidden mechanism (or none), plus instrument, aging and size effects applied by the instrument
simulator to the runs without one; each set is diagnosed with `tetragel diagnose --quasi-static`
against the model campaign, which never sees the label. The script prints and writes the
confusion matrix, the held-out RMSLE before and after, and whether each effect was concealed at
every single rate (no significant window in any rate's own comparison).

Everything goes through the real binaries and one SQLite store (default
results/proof/tetragel.db); interrupt it at any moment and run it again: the campaigns resume,
the sets are regenerated (deterministic seeds) and diagnosed again.

  /usr/bin/python3 scripts/prove_diagnosis.py [--plan full|small] [--db PATH] [--out DIR]
                                             [--no-run] [--only SET...] [--verify SET...]
                                             [--none-parts 2|4]
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

MECHANISMS = ["none", "drainage", "viscoelastic", "compliance", "pre_compression", "aging",
              "size_scatter"]

# The instrument for the small bead (as scripts/recovery.sh): a 10x finer load cell than the
# paper's texture analyser, since the bead's forces are mN; 5 kHz (decimated to one sample per
# micrometre at slow rates).
# One recording per bead: --replicates is each truth campaign's beads per rate (a replicate k
# beyond them would take bead k mod n again).
LOAD_CELL = ["--force-resolution", "0.0001", "--force-offset-sd", "0.0002",
             "--force-noise", "0.00003"]
INSTRUMENT = ["--max-strain", "0.5", "--sample-rate", "5000", "--decimate"] + LOAD_CELL

# beta [1/day] of the aging sets; the two batches' ages [days] and their reference (mean).
AGES = (30.0, 320.0)


# Every truth is two campaigns of 4 beads per rate each (proof-truth-T and proof-truth-T-more):
# a set's part is synthesised from each.
def parts(truth, extra, **kw):
    """Both campaigns of a truth of the full plan."""
    return [dict(truth=t, extra=list(extra), **kw) for t in (truth, truth + "-more")]


# The none truths behind the none, instrument, aging and size sets have two more (2026-12-24):
# with --none-parts 4 those sets get 16 recordings per rate, which lowers the scatter floor of a
# held-out cell (docs/diagnose.md, Step 4) from 0.13-0.15 to 0.11-0.12 (docs/diagnosis-proof.md,
# "Sixteen recordings per rate": more sets halved, and three no longer concealed at one rate).
MORE_NONE = ("-more2", "-more3")


def with_more_none(spec):
    """--none-parts 4: a set built from none-a's or none-b's campaigns gets their two more."""
    out = dict(spec, parts=[])
    for part in spec["parts"]:
        out["parts"].append(part)
        if part["truth"] in ("none-a-more", "none-b-more"):
            base = part["truth"][:-len("-more")]
            out["parts"] += [dict(part, truth=base + m) for m in MORE_NONE]
    return out


def aging(beta, young, old):
    ref = 0.5 * (AGES[0] + AGES[1])
    factor = lambda age: ["--start-height", "1.5",
                          "--stiffness-factor", "%.6g" % math.exp(beta * (age - ref))]
    return {"label": "aging", "amplitude": "beta = %g / day (ages %g, %g days)" % (beta, *AGES),
            "parts": parts(young, factor(AGES[0]), batch="young", age=AGES[0]) +
                     parts(old, factor(AGES[1]), batch="old", age=AGES[1])}


# A hold test: loaded to 30 % strain, held 5 s (real; five times the hidden tau, so that the
# relaxation's time is measured, not only its amount); every sample kept (the instrument's
# decimation is by travel) and no ringing (its 20 Hz would be a drift on the hold).
def hold(seconds):
    return ["--protocol", "relaxation", "--target-strain", "0.3", "--hold-time", str(seconds),
            "--sample-rate", "5000", "--ringing", "0"]


HOLD = hold(5.0)
# The drainage set's holds: 0.5 s (real), many times its hold relaxation (~10 ms real).
HOLD_SHORT = hold(0.5)

# "At the floor": a held-out RMSLE after within this factor of the one an exact model would leave.
AT_FLOOR = 1.25


def two_sizes(truth, label, amplitude, monotonic_06=None,
              sizes=(("0.6", 4, "1.5"), ("0.75", 3, "2.0")), hold="hold5", hold_protocol=HOLD,
              hold_beads=None, more_holds=False):
    """Monotonic and hold recordings of two bead sizes (each (diameter ratio, beads per rate,
    start height); by default 0.6 and 0.75), each size diagnosed against the model of its size
    (proof-model-R, the 0.6 bead's being proof-model, and proof-model-R-HOLD for the holds);
    monotonic_06 names a one-size truth of the same mechanism whose beads stand for the 0.6
    bead's monotonic part; hold_beads: the hold campaigns' beads per rate (default: the size's);
    more_holds: each size's holds also from a second campaign of beads of its own (TRUTH-R-HOLD-
    more), doubling them."""
    out = {"label": label, "amplitude": amplitude, "parts": [], "models": []}
    for size, _, _ in sizes:
        out["models"].append("proof-model" if size == "0.6" else "proof-model-" + size)
    # The holds' model at the recorded rates and hold (its holds as long, in simulated time, as
    # the truths'): the baseline's own hold is not the same on every time scale.
    out["models"] += ["proof-model-%s-%s" % (size, hold) for size, _, _ in sizes]
    for size, beads, height in sizes:
        base = dict(batch="d" + size)
        monotonic = monotonic_06 if size == "0.6" and monotonic_06 else "%s-%s" % (truth, size)
        out["parts"].append(dict(truth=monotonic, extra=["--start-height", height],
                                 replicates=beads, **base))
        for suffix in ("", "-more") if more_holds else ("",):
            out["parts"].append(dict(truth="%s-%s-%s%s" % (truth, size, hold, suffix),
                                     extra=["--start-height", height], protocol=hold_protocol,
                                     replicates=hold_beads or beads, **base))
    return out


def plain(truth, label, amplitude, extra=(), start_height="1.5"):
    return {"label": label, "amplitude": amplitude,
            "parts": parts(truth, ["--start-height", start_height] + list(extra))}


PLANS = {
    # The in-suite version (tests/integration/diagnosis_proof_test.cpp): 3 rates x 3 beads, one
    # hidden solver mechanism (drainage), the instrument's compliance, and none.
    "small": {
        "dir": "campaigns/proof/small",
        "beads_per_rate": 3,
        "model": "proof-small-model",
        "prefix": "proof-small-truth-",
        "sets": {
            "none": {"label": "none", "amplitude": "-",
                     "parts": [{"truth": "none", "extra": ["--start-height", "1.5"]}]},
            "drainage": {"label": "drainage", "amplitude": "k = 5e-13 m^2, K = 1e6 Pa",
                         "parts": [{"truth": "drainage", "extra": ["--start-height", "1.5"]}]},
            "compliance": {"label": "compliance", "amplitude": "k_c = 500 N/m",
                           "parts": [{"truth": "none", "extra": ["--start-height", "1.5",
                                                                  "--frame-stiffness", "500"]}]},
        },
    },
    "full": {
        "dir": "campaigns/proof",
        "beads_per_rate": 4,
        "prefix": "proof-truth-",
        "model": "proof-model",
        "sets": {
            "none-a": plain("none-a", "none", "-"),
            "none-b": plain("none-b", "none", "-"),
            # Nothing hidden, in the two-size design with 5 s holds (viscoelastic-d to -g): the
            # false-mechanism check of the hold test and the hold-time size test.
            "none-c": two_sizes("none-c", "none", "-; two sizes, 5 s holds (twice as many)",
                                more_holds=True),
            "viscoelastic-a": plain("viscoelastic-a", "viscoelastic",
                                    "Maxwell ratio 5, tau 1 s"),
            "viscoelastic-b": plain("viscoelastic-b", "viscoelastic",
                                    "Maxwell ratio 3, tau 0.3 s"),
            "viscoelastic-c": plain("viscoelastic-c", "viscoelastic",
                                    "Maxwell ratio 30, tau 1 s"),
            "drainage-a": plain("drainage-a", "drainage", "k = 1e-13 m^2, K = 1e6 Pa"),
            "drainage-b": plain("drainage-b", "drainage", "k = 2e-13 m^2, K = 1e6 Pa"),
            "compliance-a": plain("none-a", "compliance", "k_c = 1000 N/m",
                                  ["--frame-stiffness", "1000"]),
            "compliance-b": plain("none-b", "compliance", "k_c = 1500 N/m",
                                  ["--frame-stiffness", "1500"]),
            "aging-a": aging(0.002, "none-a", "none-b"),
            "aging-b": aging(-0.0015, "none-b", "none-a"),
            # Aging in the solver (mechanisms.aging, 2026-12-25): the two batches are solver runs
            # of their own beads at their ages, not the none truths' forces scaled by synth.
            "aging-c": {"label": "aging",
                        "amplitude": "beta = 0.002 / day in the solver (ages 30, 320 days)",
                        "parts": parts("aging-c-young", ["--start-height", "1.5"], batch="young",
                                       age=AGES[0]) +
                                 parts("aging-c-old", ["--start-height", "1.5"], batch="old",
                                       age=AGES[1])},
            "size_scatter-a": plain("none-a", "size_scatter", "diameter sd 0.30 mm",
                                    ["--diameter", "1.33", "--diameter-sd", "0.30"], "2.6"),
            "viscoelastic-d": two_sizes("viscoelastic-d", "viscoelastic",
                                        "Maxwell ratio 5 on the water contacts, tau 1 s; "
                                        "two sizes, 5 s holds"),
            "viscoelastic-e": two_sizes("viscoelastic-e", "viscoelastic",
                                        "Maxwell ratio 2 on the water contacts, tau 1 s; "
                                        "two sizes, 5 s holds"),
            # viscoelastic-a and -b's mechanism (the network's bonds) at two sizes with holds:
            # the one-size monotonic sets above show nothing beyond the scatter.
            # (With 3-4 holds per size and rate they were located in the holds, not named: each
            # has a second hold campaign since 2026-12-24.)
            "viscoelastic-f": two_sizes("viscoelastic-f", "viscoelastic",
                                        "Maxwell ratio 5 on the network bonds, tau 1 s; "
                                        "two sizes, 5 s holds (twice as many)", "viscoelastic-a",
                                        more_holds=True),
            "viscoelastic-g": two_sizes("viscoelastic-g", "viscoelastic",
                                        "Maxwell ratio 3 on the network bonds, tau 0.3 s; "
                                        "two sizes, 5 s holds (twice as many)", "viscoelastic-b",
                                        more_holds=True),
            # Drainage at two sizes with holds at 0.3 and 1 mm/s, where the drag's time, not
            # the baseline's rearrangements, sets the hold (k = 1.2e-12 m^2 in the run at
            # 1 mm/s: docs/mechanisms.md section 2). (The 0.55 bead, tried for a larger size
            # ratio, ended early - a sphere through a wall or another - in 4 of 8 model runs at
            # strain 0.30-0.45 and in 14 of 16 drainage runs at 0.25-0.48.)
            "drainage-c": two_sizes("drainage-c", "drainage",
                                    "k = 2.4e-14 m^2, K = 1e6 Pa; two sizes, 0.5 s holds",
                                    hold="hold", hold_protocol=HOLD_SHORT, hold_beads=4),
            # (seed 1456 draws a bead of 0.41 mm, below half the mean: the next seed)
            "size_scatter-b": dict(plain("none-b", "size_scatter", "diameter sd 0.22 mm",
                                         ["--diameter", "1.33", "--diameter-sd", "0.22"], "2.3"),
                                   seed_offset=1),
        },
    },
}


def run(argv, **kw):
    p = subprocess.run(argv, cwd=ROOT, text=True, capture_output=True, **kw)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s%s" % (p.returncode, " ".join(argv), p.stdout, p.stderr))
    return p.stdout


def make_set(args, name, spec):
    """Synthesise the set's parts, merge them into one folder and import it."""
    out = os.path.join(args.out, "recordings", name)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    merged = None
    for i, part in enumerate(spec["parts"]):
        tmp = out + ".part%d" % i
        shutil.rmtree(tmp, ignore_errors=True)
        argv = [args.bin + "/tetragel", "synth", "--truth", "campaign",
                "--campaign", args.prefix + part["truth"], "--db", args.db, "--out", tmp,
                "--seed", str(17 + 1000 * i + sum(map(ord, name)) + spec.get("seed_offset", 0)),
                "--description", "diagnosis proof set " + name,
                "--replicates", str(part.get("replicates", args.beads_per_rate))]
        argv += LOAD_CELL + part["protocol"] if "protocol" in part else INSTRUMENT
        argv += part["extra"]
        if "batch" in part:
            argv += ["--batch", part["batch"]]
        if "age" in part:
            argv += ["--age-days", str(part["age"])]
        run(argv)
        manifest = json.load(open(os.path.join(tmp, "manifest.json")))
        # Each part's defaults (protocol, start height, batch) go into its own entries: the
        # merged manifest's defaults would otherwise be the first part's for every entry.
        defaults = manifest.pop("defaults", {})
        for entry in manifest["recordings"]:
            for key, value in defaults.items():
                entry.setdefault(key, value)
            new = "p%d_%s" % (i, entry["file"])
            shutil.move(os.path.join(tmp, entry["file"]), os.path.join(out, new))
            entry["file"] = new
            entry["replicate"] = "p%d%s" % (i, entry["replicate"])
            if "batch" in part:
                entry["batch"] = part["batch"]
            if "age" in part:
                entry["age_days"] = part["age"]
        if merged is None:
            merged = manifest
            merged["provenance"] = {"parts": [manifest["provenance"]]}
        else:
            merged["recordings"] += manifest["recordings"]
            merged["provenance"]["parts"].append(manifest["provenance"])
        shutil.rmtree(tmp)
    with open(os.path.join(out, "manifest.json"), "w") as f:
        json.dump(merged, f, indent=1)
    run([args.bin + "/tetragel", "recordings", "import", out, "--name", "proof-" + name,
         "--replace", "--db", args.db])


def summarise(report):
    """The numbers of one diagnosis report."""
    def mean(rows, key):
        values = [r[key] for r in rows if r.get(key) is not None]
        return sum(values) / len(values) if values else None
    per_rate_windows = sum(len(g["windows"]) for g in report["groups"])
    worst = max(report["groups"], key=lambda g: g["max_abs_z"] or 0.0, default=None)
    return {
        "named": report["mechanism"],
        "confidence": report.get("confidence"),
        "located": len(report["located"]),
        "patterns": sorted({l["pattern"] for l in report["located"]}),
        # Concealed: no single rate's comparison has a significant window (only the
        # across-rates tests, or Name's held-out scores, can see the effect).
        "concealed": per_rate_windows == 0,
        # The rate with the largest pointwise |z|, and that rate's critical value (a window needs
        # 10 consecutive points beyond it).
        "max_abs_z_single_rate": worst["max_abs_z"] if worst else None,
        "z_crit_single_rate": worst["z_crit"] if worst else None,
        "before_relative": mean(report["rmsle_before"], "relative"),
        "after_relative": mean(report["rmsle_after"], "relative"),
        "before_log1p": mean(report["rmsle_before"], "log1p"),
        "after_log1p": mean(report["rmsle_after"], "log1p"),
        # What an exact model would leave from the scatter alone (the ensemble's finite mean and
        # the replicates'): the mean over the held-out cells, as the two above.
        "floor_relative": mean(report["rmsle_after"], "floor_relative"),
        "deltas": {e["mechanism"]: e.get("delta") for e in report["evidence"]},
        "parameters": report.get("parameters"),
    }


def time_scale_check(args, campaigns):
    """The solver's time-scale check (docs/mechanisms.md section 3) over the campaigns'
    realisations, as `tetragel status` reports it: how many carry it, how many it did not
    resolve, the smallest margin."""
    total = {"checked": 0, "unresolved": 0, "min_wave_times": None}
    for campaign in campaigns:
        ts = json.loads(run([args.bin + "/tetragel", "status", "--campaign", campaign,
                             "--format", "json", "--db", args.db]))["time_scale"]
        total["checked"] += ts["checked"]
        total["unresolved"] += ts["unresolved"]
        if ts["min_wave_times"] is not None:
            least = total["min_wave_times"]
            total["min_wave_times"] = ts["min_wave_times"] if least is None else min(
                least, ts["min_wave_times"])
    return total


def correct(label, named):
    return named == label


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plan", default="full", choices=sorted(PLANS))
    parser.add_argument("--db", default=os.path.join(ROOT, "results/proof/tetragel.db"))
    parser.add_argument("--out", default=None, help="default: the database's folder")
    parser.add_argument("--bin", default=os.path.join(ROOT, "build/bin"))
    parser.add_argument("--workers", default="2")
    parser.add_argument("--only", nargs="*",
                        help="run the campaigns of and diagnose only these sets; their entries "
                             "replace those in the output folder's proof.json of the same plan, "
                             "the other sets' entries are kept")
    parser.add_argument("--none-parts", default="2", choices=["2", "4"],
                        help="campaigns of 4 beads per rate behind the none, instrument, aging "
                             "and size sets: 2 (8 recordings per rate, the matrix) or 4 (16)")
    parser.add_argument("--no-run", action="store_true",
                        help="do not run the campaigns (they must be done already)")
    parser.add_argument("--verify", nargs="*", default=[],
                        help="run these sets' winners on the solver (tetragel verify: "
                             "the report's verification campaigns, ~30 min a set when not "
                             "done yet) and add the solver's RMSLE after")
    args = parser.parse_args()
    args.db = os.path.abspath(args.db)
    args.out = os.path.abspath(args.out or os.path.dirname(args.db))
    plan = PLANS[args.plan]
    if args.none_parts == "4":
        plan = dict(plan, sets={n: with_more_none(spec) for n, spec in plan["sets"].items()})
    os.makedirs(args.out, exist_ok=True)

    args.prefix = plan["prefix"]
    args.beads_per_rate = plan["beads_per_rate"]
    # --only runs the campaigns of those sets alone.
    chosen = [spec for name, spec in plan["sets"].items() if not args.only or name in args.only]
    truths = sorted({p["truth"] for spec in chosen for p in spec["parts"]})
    # Each set's models (the plan's model unless the set names its own), the plan's model first.
    models = sorted({m for spec in chosen for m in spec.get("models", [plan["model"]])})
    if plan["model"] in models:
        models = [plan["model"]] + [m for m in models if m != plan["model"]]
    campaigns = models + [plan["prefix"] + t for t in truths]
    for campaign in [] if args.no_run else campaigns:
        path = os.path.join(plan["dir"], campaign + ".json")
        print("== run %s" % path, flush=True)
        run([args.bin + "/tetragel", "run", path, "--db", args.db, "--workers", args.workers,
             "--quiet"])

    results = {}
    for name, spec in plan["sets"].items():
        if args.only and name not in args.only:
            continue
        make_set(args, name, spec)
        report_dir = os.path.join(args.out, "reports", name)
        shutil.rmtree(report_dir, ignore_errors=True)  # no verification file of an earlier run
        models = []
        for m in spec.get("models", [plan["model"]]):
            models += ["--campaign", m]
        report = json.loads(run([args.bin + "/tetragel", "diagnose"] + models +
                                ["--recordings", "proof-" + name, "--quasi-static",
                                 "--format", "json", "--report", report_dir, "--db", args.db]))
        s = summarise(report)
        s.update({"set": name, "truth": spec["label"], "amplitude": spec["amplitude"],
                  "solver_after_relative": None,
                  "time_scale": time_scale_check(
                      args, sorted({args.prefix + p["truth"] for p in spec["parts"]}))})
        if name in args.verify and report.get("verification"):
            run([args.bin + "/tetragel", "verify", report_dir, "--db", args.db,
                 "--workers", args.workers, "--format", "json"])
            verified = json.load(open(os.path.join(report_dir, "verification.json")))
            # One entry per verified mechanism (a tie has two): the best. Monotonic cells only
            # (the verification campaigns are monotonic), with their own before.
            # The means are of the relative form (verification.json "mean": {"before": x, ...}).
            best = min(verified["verified"], key=lambda v: v["mean"]["solver_after"])
            # Held out from the solver fit when there was one (its training cells left out).
            mean = best.get("mean_held_out") if verified.get("fitted") else best["mean"]
            s["solver_before_relative"] = mean["before"]
            s["solver_after_relative"] = mean["solver_after"]
        results[name] = s
        print("%-16s truth %-13s named %-26s conf %.2f  concealed %-5s  RMSLE %.3f -> %.3f" % (
            name, spec["label"], s["named"], s["confidence"] or 0.0, s["concealed"],
            s["before_relative"] or float("nan"), s["after_relative"] or float("nan")),
            flush=True)

    # --only updates those sets in the folder's proof.json of the same plan and keeps the others,
    # so that the matrix stays the whole one (each set's entry says when it was diagnosed).
    for r in results.values():
        r["diagnosed"] = time.strftime("%Y-%m-%d")
    summary_file = os.path.join(args.out, "proof.json")
    if args.only and os.path.exists(summary_file):
        with open(summary_file) as f:
            earlier = json.load(f)
        if (earlier.get("plan") == args.plan and
                earlier.get("none_parts", "2") == args.none_parts):
            kept = {n: r for n, r in earlier.get("sets", {}).items()
                    if n not in results and n in plan["sets"]}
            merged = dict(kept, **results)
            results = {n: merged[n] for n in plan["sets"] if n in merged}
    labels = [m for m in MECHANISMS if any(r["truth"] == m for r in results.values())]
    named = sorted({r["named"] for r in results.values()} - set(MECHANISMS))
    columns = MECHANISMS + named
    matrix = {t: {c: 0 for c in columns} for t in labels}
    for r in results.values():
        matrix[r["truth"]][r["named"]] += 1
    right = sum(correct(r["truth"], r["named"]) for r in results.values())
    false_on_none = sum(r["named"] != "none" for r in results.values() if r["truth"] == "none")
    halved = [r["set"] for r in results.values()
              if r["truth"] != "none" and correct(r["truth"], r["named"])
              and r["after_relative"] is not None
              and r["after_relative"] <= 0.5 * r["before_relative"]]
    # Correctly named effect sets not halved whose RMSLE after is within AT_FLOOR of the floor:
    # the fit left no more than the scatter would with an exact model.
    at_floor = [r["set"] for r in results.values()
                if r["truth"] != "none" and correct(r["truth"], r["named"])
                and r["set"] not in halved and r.get("floor_relative")
                and r["after_relative"] is not None
                and r["after_relative"] <= AT_FLOOR * r["floor_relative"]]
    summary = {"plan": args.plan, "none_parts": args.none_parts, "sets": results,
               "matrix": matrix, "columns": columns,
               "correct": right, "total": len(results), "false_on_none": false_on_none,
               "halved": halved, "at_floor": at_floor}
    with open(summary_file, "w") as f:
        json.dump(summary, f, indent=1)

    # A tie's name ("viscoelastic|drainage") inside a Markdown cell: its bar escaped.
    cell = lambda text: text.replace("|", "\\|")
    lines = ["| truth \\ named | " + " | ".join(cell(c) for c in columns) + " |",
             "|---|" + "---|" * len(columns)]
    for t in labels:
        lines.append("| %s | " % t + " | ".join(str(matrix[t][c] or "") for c in columns) + " |")
    lines += ["", "| set | amplitude | located (entries) | named | confidence | concealed at every "
              "rate (max z / z_crit) | held-out RMSLE before -> after (relative; log1p) | "
              "scatter floor (relative) | "
              "solver: monotonic before -> after (relative; --verify; held out from the solver fit) "
              "| truth runs not resolved at their time scale (of those checked; least wave times) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results.values():
        solver = r.get("solver_after_relative")
        ts = r.get("time_scale") or {"checked": 0}
        checked = "-" if not ts["checked"] else "%d / %d (%.2g)" % (
            ts["unresolved"], ts["checked"], ts["min_wave_times"])
        floor = r.get("floor_relative")
        lines.append("| %s | %s | %d | %s | %.2f | %s (%.1f / %.1f) | %.3f -> %.3f; %.4f -> %.4f "
                     "| %s | %s | %s |" % (
            r["set"], r["amplitude"], r["located"], cell(r["named"]), r["confidence"] or 0.0,
            "yes" if r["concealed"] else "no", r["max_abs_z_single_rate"],
            r["z_crit_single_rate"] or 0.0, r["before_relative"] or 0.0,
            r["after_relative"] or 0.0, r["before_log1p"] or 0.0, r["after_log1p"] or 0.0,
            "-" if floor is None else "%.3f" % floor,
            "-" if solver is None else "%.3f -> %.3f" % (r["solver_before_relative"], solver),
            checked))
    lines.append("")
    lines.append("%d / %d named correctly; %d false mechanism(s) on the none sets; held-out RMSLE "
                 "halved on %d of the %d correctly named effect sets; of the others, %d end "
                 "within %g x the scatter floor." % (
                     right, len(results), false_on_none, len(halved),
                     sum(correct(r["truth"], r["named"]) for r in results.values()
                         if r["truth"] != "none"), len(at_floor), AT_FLOOR))
    text = "\n".join(lines) + "\n"
    with open(os.path.join(args.out, "proof.md"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
