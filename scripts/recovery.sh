#!/usr/bin/env bash
# The calibration recovery experiment (issue 7; docs/calibration.md, "Recovery on a bead whose
# parameters are known"): a truth ensemble of the small coarse bead with the Table 3a cohesion at
# 50, 100 and 200 mm/s, turned into recordings by the instrument simulator; a calibration of
# h11 and s_max against the 100 mm/s recordings; a validation of the best parameters at 50 and
# 200 mm/s. Everything goes into its own store, results/recovery/tetragel.db (override with
# DB=...). About 110 realisations of ~10 s each: ~15 minutes on 2 quiet cores. Interrupt it at
# any moment and run it again: every step resumes.
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${DB:-results/recovery/tetragel.db}
OUT=$(dirname "$DB")
BIN=build/bin
mkdir -p "$OUT"

echo "== truth: campaigns/recovery-truth.json (12 realisations)"
"$BIN/tetragel" run campaigns/recovery-truth.json --db "$DB"

echo "== recordings: 4 per rate, one per truth realisation, through the instrument simulator"
# A 10x finer load cell than the paper's texture analyser: the small bead's forces are mN.
"$BIN/tetragel" synth --truth campaign --campaign recovery-truth --db "$DB" \
  --out "$OUT/recordings" --overwrite --replicates 4 --max-strain 0.5 --seed 7 \
  --sample-rate 50000 --start-height 1.4 --force-resolution 0.0001 --force-offset-sd 0.0002 \
  --force-noise 0.00003 > /dev/null
"$BIN/tetragel" recordings import "$OUT/recordings" --name recovery-truth --replace --db "$DB" \
  > /dev/null
"$BIN/tetragel" recordings show recovery-truth --db "$DB"

echo "== calibration: campaigns/recovery-calibration.json"
"$BIN/tetragel" run campaigns/recovery-calibration.json --db "$DB"
"$BIN/tetragel" query calibration --campaign recovery-calibration --db "$DB"
"$BIN/tetragel" plot --campaign recovery-calibration --kind calibration --db "$DB"

echo "== validation of the best parameters at the other rates"
"$BIN/tetragel" query calibration --campaign recovery-calibration --db "$DB" --format json |
  /usr/bin/python3 -c '
import json, sys
best = json.load(sys.stdin)["best"]
calibration = json.load(open("campaigns/recovery-calibration.json"))
run = calibration["run"]
run["overrides"] = best["overrides"]
del run["protocol"]["rate_mm_s"]
json.dump({"name": "recovery-validation", "kind": "validation",
           "description": "The recovery experiment: the calibrated best (%s) at every rate of "
                          "recovery-truth except the calibration rate" % json.dumps(best["parameters"]),
           "run": run, "seeds": {"count": 3, "first": 1},
           "validation": {"recordings": "recovery-truth", "calibration_rate_mm_s": 100},
           "failure_policy": {"retries": 1, "on_failure": "keep_going"}},
          open(sys.argv[1], "w"), indent=2)
' "$OUT/recovery-validation.json"
# The floor: the same validation with the true parameters (the truth's seeds are 101-104, these
# are 1-3, so even the truth does not reach zero).
/usr/bin/python3 -c '
import json, sys
v = json.load(open(sys.argv[1]))
v["name"] = "recovery-validation-truth"
v["description"] = "The recovery experiment: the true parameters (Table 3a) at every rate of recovery-truth, seeds 1-3"
v["run"]["overrides"] = json.load(open("campaigns/recovery-truth.json"))["run"]["overrides"]
del v["validation"]["calibration_rate_mm_s"]  # every rate: the floor at the calibration rate too
json.dump(v, open(sys.argv[2], "w"), indent=2)
' "$OUT/recovery-validation.json" "$OUT/recovery-validation-truth.json"
"$BIN/tetragel" run "$OUT/recovery-validation.json" --db "$DB"
"$BIN/tetragel" run "$OUT/recovery-validation-truth.json" --db "$DB"
echo "the floor: the true parameters, validated the same way"
"$BIN/tetragel" query validation --campaign recovery-validation-truth --db "$DB"
echo "the calibrated best:"
"$BIN/tetragel" query validation --campaign recovery-validation --db "$DB"
"$BIN/tetragel" plot --campaign recovery-validation --kind validation --db "$DB"
