#!/usr/bin/env bash
# Does the drainage relaxation time grow with the bead size as d^2 (docs/mechanisms.md §2)?
# Relaxation runs of the small preset (lambda = 2) at two diameter ratios and several seeds,
# loaded at 60 mm/s to strain 0.30 and held, with Darcy drag + pore pressure at two
# permeabilities and without the mechanism; then scripts/drainage_size_scaling.py fits each hold.
# Usage: scripts/drainage-size-scaling.sh [OUT_DIR]   (default results/drainage-size-scaling)
# Environment: SEEDS (default "1 2 3"), RATIOS ("0.55 0.7"), PERMEABILITIES ("1.2e-12 1.2e-13"),
# HOLD_S (0.02), RATE_MM_S (60), JOBS (2), SOLVER (build/bin/tetragel-solver), MODEL and MODULUS (below).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$here/results/drainage-size-scaling}"
solver="${SOLVER:-$here/build/bin/tetragel-solver}"
seeds="${SEEDS:-1 2 3}"
ratios="${RATIOS:-0.55 0.7}"
perms="${PERMEABILITIES:-1.2e-12 1.2e-13}"
hold="${HOLD_S:-0.02}"
rate="${RATE_MM_S:-60}"
jobs="${JOBS:-2}"
# MODEL=biot: the Biot pore fluid (docs/mechanisms.md §2) instead of the interphase drag;
# MODULUS: the pore pressure's K, or the Biot modulus M (default 1e6 Pa).
model=""
[ "${MODEL:-interphase}" = biot ] && model='"model":"biot",'
modulus="${MODULUS:-1e6}"
mkdir -p "$out"
list="$out/jobs.txt"
: > "$list"
for ratio in $ratios; do
  for k in none $perms; do
    cfg="$out/run-$ratio-$k.json"
    mech=""
    [ "$k" != none ] && mech=",\"mechanisms\":{\"drainage\":{$model\"permeability_m2\":$k,\"bulk_modulus_pa\":$modulus}}"
    printf '{"preset":"small","lambda":2.0,"diameter_ratio":%s,"protocol":{"kind":"relaxation","rate_mm_s":%s,"target_strain":0.3,"hold_time_s":%s,"sample_strain":0.002}%s,"output":{"snapshot_strains":[]}}\n' \
      "$ratio" "$rate" "$hold" "$mech" > "$cfg"
    for seed in $seeds; do
      h5="$out/$ratio-$k-$seed.h5"
      [ -f "$h5" ] || echo "$cfg $seed $h5" >> "$list"
    done
  done
done
echo "$(wc -l < "$list") runs to do in $out"
xargs -P "$jobs" -L 1 sh -c '"$0" run --config "$1" --seed "$2" --out "$3" --quiet 2> "$3.log" || echo "failed: $3"' "$solver" < "$list"
/usr/bin/python3 "$here/scripts/drainage_size_scaling.py" "$out"
