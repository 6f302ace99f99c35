#!/usr/bin/env bash
# Benchmark (not a test): `bnr reconstruct` on a 1920x1080 frame with positions and the emission
# inputs (the benchmark's synthetic "full" frame, N = 4), against a host copy of 133 MB timed in
# the same script (docs/benchmarks.md). Uses an existing build.
#   bash tests/bench/cli_bench.sh [BUILD_DIR=build] [RUNS=5]
set -euo pipefail
build=${1:-build}
runs=${2:-5}
bench=$build/tests/bench/bnr_bench_reconstruct
cli=$build/examples/cli/bnr
for t in "$bench" "$cli"; do
  [ -x "$t" ] || { echo "cli_bench.sh: $t not built (cmake --build $build)" >&2; exit 1; }
done
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bench" --write-frame "$dir" --sizes 1920x1080 --spp 4
times=()
for i in $(seq 0 "$runs"); do
  line=$("$cli" reconstruct --input "$dir/frame.exr" --gbuffer "$dir/gbuffer.exr" --spp 4 -o "$dir/out.exr" 2>&1 |
         grep '^reconstruction: ')
  ms=$(echo "$line" | sed -E 's/^reconstruction: ([0-9.]+) ms.*/\1/')
  [ "$i" -gt 0 ] && times+=("$ms")  # the first run builds the pipelines (and fills Mesa's cache)
  echo "run $i: $line"
done
median=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}')
floor=$("$bench" --floor-only --sizes 1920x1080 | sed -E 's/^floor [0-9x]+: ([0-9.]+) ms$/\1/')
awk -v m="$median" -v f="$floor" 'BEGIN { printf "bnr reconstruct, 1920x1080, N = 4, positions + emission: median %.1f ms of %d runs; floor (133 MB host copy) %.2f ms; ratio %.0fx\n", m, '"$runs"', f, m / f }'
