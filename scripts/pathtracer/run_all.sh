#!/usr/bin/env bash
# Runs `bnr_pathtracer compare` on every built-in scene at N = 1, 4, 16, 64 (128 x 128, references
# of the same tracer, cached), with and without bnr's emission inputs, and prints the markdown
# tables of docs/results.md ("The example path tracer"). Usage:
#   bash scripts/pathtracer/run_all.sh [OUT=pt-results] [extra compare options...]
# The references (4096 spp for fog and caustics, 2048 for cornell and textures) take most of the
# time the first run: about 10 min per 4096 spp on lavapipe with 2 cores; later runs reuse them.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
out="${1:-pt-results}"
shift || true
exe="$root/build/examples/pathtracer/bnr_pathtracer"
[[ -x "$exe" ]] || { echo "build bnr_pathtracer first (cmake --build build --target bnr_pathtracer)" >&2; exit 1; }
mkdir -p "$out/cache"
for entry in cornell:2048 fog:4096 caustics:4096 textures:2048; do
  scene="${entry%:*}" ref="${entry#*:}"
  for emission in on off; do
    dir="$out/${scene}_emission_${emission}"
    echo "== $scene, emission inputs $emission"
    "$exe" compare --scene "$scene" --size 128 --spp 1,4,16,64 --ref-spp "$ref" --cache "$out/cache" \
      --emission "$emission" --out "$dir" --quiet "$@" | tail -n 16
  done
done
python3 "$root/scripts/pathtracer/results_table.py" "$out"
