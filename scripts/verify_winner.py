#!/usr/bin/python3
"""The solver verification of a diagnosis's winner (issue 8 section 3, steps 3-4; docs/diagnose.md).

`tetragel diagnose --report DIR` names a mechanism and writes, for each monotonic model campaign,
a validation campaign with the fitted mechanism switched on (DIR/verify-*.json), plus the
commands that run them and diagnose the recordings against them (report.json "verification").
This script runs those commands with the real binaries and puts three numbers side by side for
every monotonic cell (rate x batch) of the recordings: the model as it was (before), the
surrogate's held-out prediction (after, screening level), and the solver with the mechanism on
(after, the verification's own comparison). It writes DIR/verification.json and
DIR/verification.md and prints the Markdown.

When the report has a calibration campaign of the winner (DIR/calibrate-*.json, report.json
"verification.calibrations": the mechanism's parameter searched on the solver against the
recordings at one training rate), it runs first, and the validation campaigns run with its best
value in place of the surrogate's (DIR/verify-*-calibrated.json, campaigns named "-calibrated").
The solver's after is then held out in every cell but the fit's own (its rate, and its bead size
when the recordings hold several; the other parameters, e.g. the relaxation time, are the
surrogate's, fitted on all the recordings); without a calibration it is an in-sample check of
the surrogate's parameters. The surrogate's after is
held out (each cell predicted by the fold that left its rate out).

  /usr/bin/python3 scripts/verify_winner.py DIR [--bin build/bin]
"""
import argparse
import json
import os
import shlex
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cell(row):
    return (row["protocol"], row["rate"], row.get("batch") or "")


def mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def fmt(x):
    return "-" if x is None else "%.3f" % x


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", help="the diagnosis report folder (diagnose --report DIR)")
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    args = ap.parse_args()
    report_file = os.path.join(args.report, "report.json")
    try:
        report = json.load(open(report_file))
    except (OSError, ValueError) as e:
        sys.exit("%s: %s" % (report_file, e))
    verification = report.get("verification")
    if not verification or not verification.get("commands"):
        sys.exit("%s: /verification: no verification campaign (mechanism %s: nothing to run on "
                 "the solver)" % (report_file, report.get("mechanism")))
    def tetragel(command):
        argv = shlex.split(command)
        if argv[0] != "tetragel":
            sys.exit("%s: /verification/commands: not a tetragel command: %s"
                     % (report_file, command))
        argv[0] = os.path.join(args.bin, "tetragel")
        print("$ " + command, file=sys.stderr, flush=True)
        p = subprocess.run(argv, cwd=ROOT, text=True, capture_output=True)
        if p.returncode != 0:
            sys.exit("failed (%d): %s\n%s%s" % (p.returncode, command, p.stdout, p.stderr))
        return p.stdout

    # The solver fit: run each calibration, take its best point's mechanisms.
    commands = list(verification["commands"])
    fitted = {}
    for c in verification.get("calibrations", []):
        if "file" not in c:
            print("calibration of %s not prepared: %s" % (c["mechanism"], c.get("error")),
                  file=sys.stderr)
            continue
        run_command = next(x for x in commands if x.startswith("tetragel run " + c["file"]))
        commands.remove(run_command)
        tetragel(run_command)
        db = shlex.split(run_command)[-1]
        q = json.loads(tetragel("tetragel query calibration --campaign %s --format json --db %s"
                                % (shlex.quote(c["name"]), shlex.quote(db))))
        if q.get("best") is None:
            sys.exit("%s: calibration %s has no best point" % (report_file, c["name"]))
        target = json.load(open(c["file"]))["calibration"]["target"]
        fitted[c["mechanism"]] = {"calibration": c["name"], "rate_mm_s": c["rate_mm_s"],
                                  "diameter_mm": target.get("diameter_mm"),
                                  "parameters": q["best"]["parameters"],
                                  "objective": q["best"]["objective"],
                                  "mechanisms": q["best"]["mechanisms"],
                                  "identifiability": q.get("identifiability")}
    # The validation campaigns with the fitted value: copies named -calibrated.
    files, names = {}, {}
    for v in verification["campaigns"]:
        if "file" not in v or v["mechanism"] not in fitted:
            continue
        campaign = json.load(open(v["file"]))
        campaign["name"] = campaign["name"][:89] + "-calibrated"
        campaign["run"]["mechanisms"] = fitted[v["mechanism"]]["mechanisms"]
        campaign["description"] += ("; the calibrated %s of %s" % (
            ", ".join(fitted[v["mechanism"]]["parameters"]), fitted[v["mechanism"]]["calibration"]))
        path = v["file"][:-len(".json")] + "-calibrated.json"
        with open(path, "w") as f:
            json.dump(campaign, f, indent=2)
            f.write("\n")
        files[v["file"]], names[v["name"]] = path, campaign["name"]
    verified_dirs = []
    for command in commands:
        argv = shlex.split(command)
        argv = [files.get(a, a) for a in argv]
        argv = [names.get(a, a) if i > 0 and argv[i - 1] == "--campaign" else a
                for i, a in enumerate(argv)]
        if argv[1] == "diagnose":
            argv += ["--format", "json"]
            verified_dirs.append(argv[argv.index("--report") + 1])
        tetragel(" ".join(shlex.quote(a) for a in argv))

    def trained_on(row):
        """The cell is the solver fit's training data: its rate and, when the fit took one bead
        size, its size."""
        for f in fitted.values():
            d, lo_hi = row.get("diameter_mm"), f["diameter_mm"]
            if abs(row["rate"] - f["rate_mm_s"]) <= 1e-9 * f["rate_mm_s"] and (
                    lo_hi is None or d is None or lo_hi[0] <= d <= lo_hi[1]):
                return True
        return False

    before = {cell(r): r for r in report["rmsle_before"]}
    surrogate = {cell(r): r for r in report["rmsle_after"]}
    out = {"report": report_file, "mechanism": report["mechanism"],
           "parameters": report["parameters"], "fitted": fitted, "verified": []}
    lines = ["# Solver verification of `%s` (%s)" % (report["mechanism"], report_file), ""]
    for mechanism, f in fitted.items():
        lines += ["Solver fit of %s (calibration `%s`, at %g mm/s): %s, objective %.3f "
                  "(relative RMSLE of the mean curve); the verification runs with it." % (
                      mechanism, f["calibration"], f["rate_mm_s"],
                      ", ".join("%s = %.4g" % kv for kv in f["parameters"].items()),
                      f["objective"]), ""]
    for vdir in verified_dirs:
        verified = json.load(open(os.path.join(vdir, "report.json")))
        # The verification diagnosis's "before" is the mechanism-on model against the recordings.
        solver = {cell(r): r for r in verified["rmsle_before"]}
        rows = []
        for key in sorted(before):
            if key[0] != "monotonic":
                continue
            rows.append({"protocol": key[0], "rate": key[1], "batch": key[2],
                         "training": trained_on(before[key]),
                         "before": {f: before[key].get(f) for f in ("relative", "log1p")},
                         "surrogate_after": {f: surrogate.get(key, {}).get(f)
                                             for f in ("relative", "log1p")},
                         "solver_after": {f: solver.get(key, {}).get(f)
                                          for f in ("relative", "log1p")}})
        summary = {k: {f: mean([r[k][f] for r in rows]) for f in ("relative", "log1p")}
                   for k in ("before", "surrogate_after", "solver_after")}
        # The held-out mean: every cell but the solver fit's training data.
        held = [r for r in rows if not r["training"]]
        summary_held = {k: {f: mean([r[k][f] for r in held]) for f in ("relative", "log1p")}
                        for k in ("before", "surrogate_after", "solver_after")}
        out["verified"].append({
            "report": os.path.join(vdir, "report.json"),
            "campaign": verified.get("campaign"),
            "mechanism_left": verified["mechanism"],
            "located_left": len(verified["located"]),
            "rows": rows, "mean": summary, "mean_held_out": summary_held})
        lines += ["Against `%s`: what the diagnosis still finds with the mechanism on: `%s`, "
                  "%d located entries." % (verified.get("campaign"), verified["mechanism"],
                                           len(verified["located"])), "",
                  "| rate [mm/s] | batch | before | surrogate after (held out) | solver after%s |"
                  % (" (calibrated)" if fitted else ""),
                  "|---|---|---|---|---|"]
        for r in rows:
            lines.append("| %g%s | %s | %s | %s | %s |" % (
                r["rate"], " (fit)" if r["training"] else "", r["batch"] or "-",
                fmt(r["before"]["relative"]),
                fmt(r["surrogate_after"]["relative"]), fmt(r["solver_after"]["relative"])))
        lines.append("| mean | | %s | %s | %s |" % tuple(
            fmt(summary[k]["relative"]) for k in ("before", "surrogate_after", "solver_after")))
        if fitted:
            lines.append("| mean held out | | %s | %s | %s |" % tuple(
                fmt(summary_held[k]["relative"])
                for k in ("before", "surrogate_after", "solver_after")))
        lines += ["", "RMSLE, relative form, strain 0.10-0.50 (log1p form in verification.json)." +
                  (" (fit): the solver fit's training data (its rate and bead size), in sample; "
                   "every other cell is held out from it." if fitted else "")]
    with open(os.path.join(args.report, "verification.json"), "w") as f:
        json.dump(out, f, indent=1)
    with open(os.path.join(args.report, "verification.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
