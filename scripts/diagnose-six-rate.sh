#!/usr/bin/env bash
# The six-rate diagnosis with holds and cycles (issue 8 §2's target; docs/diagnose.md,
# docs/diagnosis-proof.md): a recording set of the paper's six rates (0.10-3.00 mm/s) in all
# three protocols — monotonic, one cycle to 30 % strain, a 130 s hold at 30 % strain — made by
# the instrument simulator from the paper's reconstructed law (SYNTHETIC: `tetragel synth
# --truth paper`, Table 4's scatter, 5 replicates per rate and protocol), diagnosed against the
# lambda = 2 coarse model, from an empty store. Two modes (MODE=...):
#   fast (default; ~11 min on 2 cores): the model at one accelerated rate (campaigns/diagnosis/
#     six-rate-model-*.json: 30 mm/s, 4 monotonic, 2 cyclic and 2 relaxation realisations)
#     standing for all six, diagnosed with --quasi-static;
#   thorough (a cluster: ~800 CPU-hours, docs/diagnose.md "Fast and thorough"): the model at
#     each recorded rate at its real speed (six-rate-thorough-*.json: 10 beads, the same at every
#     rate, a 1 s hold), diagnosed rate by rate without --quasi-static.
# Prints the wall time of the model runs and of the diagnosis. The store and the report go to
# OUT (default results/six-rate, or results/six-rate-thorough); rerunning resumes (finished
# realisations are kept).
# Environment: MODE (fast | thorough), OUT, LAUNCH (e.g. "mpirun -n 61" or "srun": run the
# campaigns on the ranks of an MPI job, `tetragel run --mpi`, docs/cluster.md; without it the
# local pool, one solver per core), RESULTS (the result files' folder, shared by all nodes under
# LAUNCH; default: beside the store).
# Usage: [MODE=thorough] [LAUNCH="mpirun -n N"] scripts/diagnose-six-rate.sh [--help]
set -euo pipefail
if [ "${1:-}" = "--help" ] || [ "${1:-}" = "-h" ]; then
  sed -n '2,/^# Usage/p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
[ $# -eq 0 ] || { echo "usage: [MODE=fast|thorough] $0 [--help]" >&2; exit 2; }
cd "$(dirname "$0")/.."
MODE=${MODE:-fast}
case "$MODE" in
  fast) MODELS=six-rate-model; QUASI_STATIC=--quasi-static; OUT=${OUT:-results/six-rate} ;;
  thorough) MODELS=six-rate-thorough; QUASI_STATIC=; OUT=${OUT:-results/six-rate-thorough} ;;
  *) echo "MODE must be fast or thorough, not '$MODE'" >&2; exit 2 ;;
esac
DB="$OUT/tetragel.db"
BIN=build/bin
mkdir -p "$OUT/recordings"

# 1. The recordings (seconds; deterministic seeds), one folder per protocol, merged into one set.
synth() {  # protocol seed extra...
  local protocol=$1 seed=$2
  shift 2
  "$BIN/tetragel" synth --out "$OUT/recordings/$protocol" --overwrite --truth paper --cv paper \
    --match-moments --decimate --max-strain 0.62 --replicates 5 --protocol "$protocol" \
    --seed "$seed" --description "six-rate diagnosis set, $protocol" "$@" > /dev/null
}
synth monotonic 2026
synth cyclic 2027 --target-strain 0.3
synth relaxation 2028 --target-strain 0.3 --hold-time 130
/usr/bin/python3 - "$OUT/recordings" <<'PY'
import json, os, shutil, sys
root = sys.argv[1]
merged_dir = os.path.join(root, "all")
shutil.rmtree(merged_dir, ignore_errors=True)
os.makedirs(merged_dir)
merged = None
for protocol in ("monotonic", "cyclic", "relaxation"):
    part = os.path.join(root, protocol)
    m = json.load(open(os.path.join(part, "manifest.json")))
    if merged is None:
        merged = dict(m, recordings=[], description="SYNTHETIC six-rate set, three protocols")
        merged["defaults"] = {k: v for k, v in m["defaults"].items() if k != "protocol"}
        merged["provenance"] = {"parts": []}
    merged["provenance"]["parts"].append(m["provenance"])
    for entry in m["recordings"]:
        entry = dict(entry, protocol=m["defaults"]["protocol"],
                     replicate=protocol[0] + entry["replicate"])
        shutil.copy(os.path.join(part, entry["file"]), os.path.join(merged_dir, entry["file"]))
        merged["recordings"].append(entry)
json.dump(merged, open(os.path.join(merged_dir, "manifest.json"), "w"), indent=1)
PY
"$BIN/tetragel" recordings import "$OUT/recordings/all" --name six-rate-phases --replace \
  --db "$DB" > /dev/null

# 2. The model (fast: one accelerated rate; thorough: every recorded rate at its real speed),
# then the diagnosis; both timed.
start=$(date +%s)
for protocol in monotonic cyclic relaxation; do
  campaign="campaigns/diagnosis/$MODELS-$protocol.json"
  if [ -n "${LAUNCH:-}" ]; then
    # shellcheck disable=SC2086  # LAUNCH is a command line: "mpirun -n 61", "srun", ...
    $LAUNCH "$BIN/tetragel" run --mpi "$campaign" --db "$DB" ${RESULTS:+--results "$RESULTS"}
  else
    "$BIN/tetragel" run "$campaign" --db "$DB" ${RESULTS:+--results "$RESULTS"}
  fi
done
ran=$(date +%s)
# shellcheck disable=SC2086  # QUASI_STATIC is one flag or none
"$BIN/tetragel" diagnose --campaign "$MODELS-monotonic" --campaign "$MODELS-cyclic" \
  --campaign "$MODELS-relaxation" --recordings six-rate-phases $QUASI_STATIC \
  --report "$OUT/report" --db "$DB"
end=$(date +%s)
echo "$MODE mode, wall time: model runs $((ran - start)) s, diagnosis $((end - ran)) s, total $((end - start)) s"
