#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the campaign campaigns/quickstart.json
# end to end with the tetragel orchestrator (two coarse beads, lambda = 2, Table 3a cohesion, one
# solver process per core), then print the ensemble's Table-4 statistics and write the envelope
# plot. Running it again finds everything done and reprints the table. Interrupt it (Ctrl-C) at
# any moment and run it again: it resumes.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
tetragel_install_deps

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build -j"$(nproc)" --target tetragel tetragel-solver

echo "running campaigns/quickstart.json (two realisations, a few minutes on 2 cores;"
echo "store: results/tetragel.db, files and logs: results/quickstart/) ..."
build/bin/tetragel run campaigns/quickstart.json
echo
echo "Table 4 of the ensemble (mean, sample s and CV over the realisations):"
build/bin/tetragel query table4 --campaign quickstart
echo
echo "Force at chosen strains:"
build/bin/tetragel query stats --campaign quickstart --strains 0.1,0.2,0.3,0.4,0.5
build/bin/tetragel plot --campaign quickstart
