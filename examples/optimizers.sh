#!/usr/bin/env bash
# The GA against CMA-ES, with both networks, on map1-map9, seeds 0-4: generations, training
# seconds and car-ticks to the first success (docs/results.md, "The GA against CMA-ES").
#
#   pip install -e '.[cmaes]' && bash examples/optimizers.sh [OUT]
#
# Each track is one `symnav compare` (runs in OUT/mapK, reused when the script runs again);
# the combined table is its tables' rows under one header, written to OUT/table.md.
set -euo pipefail
out=${1:-runs/optimizers}
mkdir -p "$out"
for k in 1 2 3 4 5 6 7 8 9; do
  symnav compare --track "map$k" --optimizers ga,cmaes --kinds symmetric,unconstrained \
    --seeds 5 --generations 100 --set sensor.backend=batched --out "$out/map$k" -q \
    > "$out/map$k.md"
done
{
  head -n 2 "$out/map1.md"
  for k in 1 2 3 4 5 6 7 8 9; do tail -n +3 "$out/map$k.md"; done
} > "$out/table.md"
cat "$out/table.md"
