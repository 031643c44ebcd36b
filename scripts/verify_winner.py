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

The solver's after uses the parameters fitted on all the recordings (the report's "parameters"),
so it is an in-sample check of the model, not a held-out score; the surrogate's after is held
out (each cell predicted by the fold that left its rate out).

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
    verified_dirs = []
    for command in verification["commands"]:
        argv = shlex.split(command)
        if argv[0] != "tetragel":
            sys.exit("%s: /verification/commands: not a tetragel command: %s"
                     % (report_file, command))
        argv[0] = os.path.join(args.bin, "tetragel")
        if argv[1] == "diagnose":
            argv += ["--format", "json"]
            verified_dirs.append(argv[argv.index("--report") + 1])
        print("$ " + command, file=sys.stderr, flush=True)
        p = subprocess.run(argv, cwd=ROOT, text=True, capture_output=True)
        if p.returncode != 0:
            sys.exit("failed (%d): %s\n%s%s" % (p.returncode, command, p.stdout, p.stderr))

    before = {cell(r): r for r in report["rmsle_before"]}
    surrogate = {cell(r): r for r in report["rmsle_after"]}
    out = {"report": report_file, "mechanism": report["mechanism"],
           "parameters": report["parameters"], "verified": []}
    lines = ["# Solver verification of `%s` (%s)" % (report["mechanism"], report_file), ""]
    for vdir in verified_dirs:
        verified = json.load(open(os.path.join(vdir, "report.json")))
        # The verification diagnosis's "before" is the mechanism-on model against the recordings.
        solver = {cell(r): r for r in verified["rmsle_before"]}
        rows = []
        for key in sorted(before):
            if key[0] != "monotonic":
                continue
            rows.append({"protocol": key[0], "rate": key[1], "batch": key[2],
                         "before": {f: before[key].get(f) for f in ("relative", "log1p")},
                         "surrogate_after": {f: surrogate.get(key, {}).get(f)
                                             for f in ("relative", "log1p")},
                         "solver_after": {f: solver.get(key, {}).get(f)
                                          for f in ("relative", "log1p")}})
        summary = {k: {f: mean([r[k][f] for r in rows]) for f in ("relative", "log1p")}
                   for k in ("before", "surrogate_after", "solver_after")}
        out["verified"].append({
            "report": os.path.join(vdir, "report.json"),
            "campaign": verified.get("campaign"),
            "mechanism_left": verified["mechanism"],
            "located_left": len(verified["located"]),
            "rows": rows, "mean": summary})
        lines += ["Against `%s`: what the diagnosis still finds with the mechanism on: `%s`, "
                  "%d located entries." % (verified.get("campaign"), verified["mechanism"],
                                           len(verified["located"])), "",
                  "| rate [mm/s] | batch | before | surrogate after (held out) | solver after |",
                  "|---|---|---|---|---|"]
        for r in rows:
            lines.append("| %g | %s | %s | %s | %s |" % (
                r["rate"], r["batch"] or "-", fmt(r["before"]["relative"]),
                fmt(r["surrogate_after"]["relative"]), fmt(r["solver_after"]["relative"])))
        lines.append("| mean | | %s | %s | %s |" % tuple(
            fmt(summary[k]["relative"]) for k in ("before", "surrogate_after", "solver_after")))
        lines += ["", "RMSLE, relative form, strain 0.10-0.50 (log1p form in verification.json)."]
    with open(os.path.join(args.report, "verification.json"), "w") as f:
        json.dump(out, f, indent=1)
    with open(os.path.join(args.report, "verification.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
