#!/usr/bin/env bash
# Benchmark (not a test), run on a machine with a GPU from the folder gpu_bench_pack.sh made: the
# benchmark's full matrix (256², 1080p, 1440p; N = 1, 4, 16, 64; plain and full inputs; medians of
# RUNS), then `bnr reconstruct` on the benchmark's 1080p frame against the floor, all on the
# device whose name contains $BNR_DEVICE (default: NVIDIA). Writes bench.json, bench.txt, cli.txt
# and device.txt into OUT_DIR.
#   bash .gpu-bench/gpu_bench_run.sh OUT_DIR [RUNS=10] [SIZES=256x256,1920x1080,2560x1440]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:?usage: gpu_bench_run.sh OUT_DIR [RUNS] [SIZES]}
runs=${2:-10}
sizes=${3:-256x256,1920x1080,2560x1440}
mkdir -p "$out"
export LD_LIBRARY_PATH="$here/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export BNR_DEVICE=${BNR_DEVICE:-NVIDIA}
# The NVIDIA driver's Vulkan manifest, where the loader would not find it by itself.
if [ -z "${VK_DRIVER_FILES:-}" ]; then
  for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json /usr/share/vulkan/icd.d/nvidia_icd.json \
             /etc/vulkan/icd.d/nvidia_icd.json; do
    if [ -f "$icd" ] && [ "$BNR_DEVICE" = NVIDIA ]; then export VK_DRIVER_FILES=$icd; break; fi
  done
fi
{ uname -a; nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv 2>&1 || true
  echo "VK_DRIVER_FILES=${VK_DRIVER_FILES:-}"; } > "$out/device.txt"
bench=$here/bin/bnr_bench_reconstruct
cli=$here/bin/bnr
set -o pipefail
"$bench" --sizes "$sizes" --spp 1,4,16,64 --runs "$runs" --inputs plain,full --json "$out/bench.json" 2>&1 | tee "$out/bench.txt"
# The CLI on the benchmark's 1080p frame (positions and emission inputs, N = 4), as cli_bench.sh
# does: the first run builds the pipelines, the median of the others against the floor.
frame=$(mktemp -d)
trap 'rm -rf "$frame"' EXIT
"$bench" --write-frame "$frame" --sizes 1920x1080 --spp 4 > /dev/null
times=()
for i in 0 1 2 3 4 5; do
  line=$("$cli" reconstruct --input "$frame/frame.exr" --gbuffer "$frame/gbuffer.exr" --spp 4 --pass-times \
         -o "$frame/out.exr" 2>&1 | grep -E '^(device|reconstruction|pass times)' | tr '\n' ' ')
  echo "run $i: $line" | tee -a "$out/cli.txt"
  ms=$(echo "$line" | sed -E 's/.*reconstruction: ([0-9.]+) ms.*/\1/')
  [ "$i" -gt 0 ] && times+=("$ms")
done
median=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}')
floor=$("$bench" --floor-only --sizes 1920x1080 | sed -E 's/^floor [0-9x]+: ([0-9.]+) ms$/\1/')
awk -v m="$median" -v f="$floor" 'BEGIN { printf "bnr reconstruct, 1920x1080, N = 4, positions + emission: median %.1f ms of 5 runs; floor (133 MB host copy) %.2f ms; ratio %.1fx\n", m, f, m / f }' | tee -a "$out/cli.txt"
