#!/usr/bin/env bash
# README command 1: install what is missing, build, and run a small real bead compression
# (coarse resolution lambda = 2, Table 3a cohesion, 30 mm/s, two packing seeds in parallel),
# then print the forces at strain 0.2 / 0.4 / 0.5 and write a force-strain plot.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
tetragel_install_deps

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build -j"$(nproc)" --target tetragel-solver

out=results/quickstart
mkdir -p "$out"
config=campaigns/runs/quickstart-coarse.json
for seed in 1 2; do
  if [ -f "$out/seed$seed.h5" ]; then
    echo "seed $seed: already done ($out/seed$seed.h5)"
  else
    build/bin/tetragel-solver run --config "$config" --seed "$seed" --out "$out/seed$seed.h5" \
      > "$out/seed$seed.log" 2>&1 &
  fi
done
echo "running the realisations (a few minutes; logs in $out/seed*.log) ..."
wait
/usr/bin/python3 scripts/plot_curve.py "$out/force_strain.png" "$out"/seed*.h5
