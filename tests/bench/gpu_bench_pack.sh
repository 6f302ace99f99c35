#!/usr/bin/env bash
# Benchmark (not a test): packs what tests/bench/gpu_bench_run.sh needs on a machine with a GPU
# that cannot install packages (docs/benchmarks.md, "On a real GPU"): the benchmark and the CLI as
# built here, the shared libraries they load (the Vulkan loader, OpenEXR) and the CLI benchmark's
# script, into one folder that travels with the working tree.
#   bash tests/bench/gpu_bench_pack.sh [BUILD_DIR=build] [PACK=.gpu-bench]   (from the repository root)
set -euo pipefail
[ -f tests/bench/gpu_bench_run.sh ] && [ -d .git ] ||
  { echo "gpu_bench_pack.sh: run it from the repository root" >&2; exit 1; }
build=${1:-build}
pack=${2:-.gpu-bench}
bench=$build/tests/bench/bnr_bench_reconstruct
cli=$build/examples/cli/bnr
for t in "$bench" "$cli"; do
  [ -x "$t" ] || { echo "gpu_bench_pack.sh: $t not built (cmake --build $build)" >&2; exit 1; }
done
rm -rf "$pack.tmp"
mkdir -p "$pack.tmp/bin" "$pack.tmp/lib"
cp "$bench" "$cli" "$pack.tmp/bin/"
# Every library the two load except the C runtime's own (the other machine has those).
for lib in $(ldd "$bench" "$cli" | awk '/=> \// {print $3}' | sort -u); do
  case "$(basename "$lib")" in
    libc.so.*|libm.so.*|libgcc_s.so.*|libstdc++.so.*|ld-linux*) ;;
    *) cp -L "$lib" "$pack.tmp/lib/" ;;
  esac
done
cp tests/bench/gpu_bench_run.sh "$pack.tmp/"
rm -rf "$pack"
mv "$pack.tmp" "$pack"
grep -qxF "/$pack/" .git/info/exclude 2>/dev/null || echo "/$pack/" >> .git/info/exclude
echo "packed $(du -sh "$pack" | cut -f1) into $pack: carry it and run 'bash $pack/gpu_bench_run.sh OUT_DIR'"
