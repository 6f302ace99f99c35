#!/usr/bin/env bash
# Benchmark (not a test): two builds of bnr against each other on this machine. Runs each build's
# bnr_bench_reconstruct in turn, ROUNDS times (A, B, A, B, ...), and reports per configuration the
# medians of both and the median of the per-round ratios B / A, for the passes and every pass. A
# shared VM drifts by ±25% within minutes (docs/benchmarks.md), so only ratios of runs made close
# together compare; one run of each build, minutes apart, does not.
#   bash tests/bench/ab_bench.sh BUILD_A BUILD_B [ROUNDS=3] [bench options, default: --sizes 1920x1080 --spp 4 --runs 3 --inputs full]
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: ab_bench.sh BUILD_A BUILD_B [ROUNDS=3] [bnr_bench_reconstruct options]" >&2
  exit 2
fi
a=$1
b=$2
shift 2
rounds=3
if [ $# -gt 0 ]; then
  rounds=$1
  shift
fi
case "$rounds" in '' | *[!0-9]* | 0) echo "ab_bench.sh: ROUNDS must be a positive integer, got '$rounds'" >&2; exit 2 ;; esac
options=("$@")
[ ${#options[@]} -gt 0 ] || options=(--sizes 1920x1080 --spp 4 --runs 3 --inputs full)
for build in "$a" "$b"; do
  [ -x "$build/tests/bench/bnr_bench_reconstruct" ] ||
    { echo "ab_bench.sh: $build/tests/bench/bnr_bench_reconstruct not built (cmake --build $build)" >&2; exit 1; }
done
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
for r in $(seq 1 "$rounds"); do
  for side in A B; do
    build=$a
    [ "$side" = B ] && build=$b
    "$build/tests/bench/bnr_bench_reconstruct" "${options[@]}" --json "$dir/$side-$r.json" > "$dir/$side-$r.log" 2>&1 ||
      { cat "$dir/$side-$r.log" >&2; echo "ab_bench.sh: the benchmark of $build failed" >&2; exit 1; }
    echo "round $r/$rounds: $side done"
  done
done
python3 "$(dirname "$0")/ab_summary.py" "$a" "$b" "$dir"
