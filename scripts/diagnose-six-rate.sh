#!/usr/bin/env bash
# The six-rate diagnosis with holds and cycles (issue 8 §2's target; docs/diagnose.md,
# docs/diagnosis-proof.md): a recording set of the paper's six rates (0.10-3.00 mm/s) in all
# three protocols — monotonic, one cycle to 30 % strain, a 130 s hold at 30 % strain — made by
# the instrument simulator from the paper's reconstructed law (SYNTHETIC: `tetragel synth
# --truth paper`, Table 4's scatter, 5 replicates per rate and protocol), diagnosed against the
# lambda = 2 coarse model at one accelerated rate (campaigns/diagnosis/: 30 mm/s, 4 monotonic,
# 2 cyclic and 2 relaxation realisations) with --quasi-static, from an empty store.
# Prints the wall time of the model runs and of the diagnosis. The store and the report go to
# results/six-rate/ (override with OUT=...); rerunning resumes (finished realisations are kept).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-results/six-rate}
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

# 2. The model at one accelerated rate, then the diagnosis; both timed.
start=$(date +%s)
for protocol in monotonic cyclic relaxation; do
  "$BIN/tetragel" run "campaigns/diagnosis/six-rate-model-$protocol.json" --db "$DB"
done
ran=$(date +%s)
"$BIN/tetragel" diagnose --campaign six-rate-model-monotonic --campaign six-rate-model-cyclic \
  --campaign six-rate-model-relaxation --recordings six-rate-phases --quasi-static \
  --report "$OUT/report" --db "$DB"
end=$(date +%s)
echo "wall time: model runs $((ran - start)) s, diagnosis $((end - ran)) s, total $((end - start)) s"
