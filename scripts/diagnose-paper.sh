#!/usr/bin/env bash
# The diagnosis of the shipped reconstruction of the paper's recordings (issue 8 §4, last point;
# docs/diagnosis-proof.md): the model at lambda = 2 (campaigns/resolution-lambda2.json: the coarse
# preset, Table 3a, 30 mm/s, 4 seeds; quasi-static there, docs/comparison.md) against
# campaigns/data/paper-synthetic (0.10-3.00 mm/s, 10 replicates each) with --quasi-static: the
# one accelerated ensemble stands for every recorded rate. About 20 CPU-minutes for the four
# realisations (nothing when they are already in the store); the diagnosis itself takes a second.
# The report (Markdown, JSON, and a validation campaign that switches the named mechanism on)
# goes to results/diagnosis-paper/. Override the store with DB=...
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${DB:-results/tetragel.db}
BIN=build/bin
"$BIN/tetragel" run campaigns/resolution-lambda2.json --db "$DB"
"$BIN/tetragel" recordings import campaigns/data/paper-synthetic --name paper-synthetic --replace \
  --db "$DB" > /dev/null
"$BIN/tetragel" diagnose --campaign resolution-lambda2 --recordings paper-synthetic --quasi-static \
  --report results/diagnosis-paper --db "$DB"
