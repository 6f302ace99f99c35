#!/usr/bin/env bash
# The main job on the built-in default: builds bnr and its example path tracer, renders the built-in
# scene progressively with plain Monte Carlo and with blue-noise dithered sampling (BNDS),
# reconstructs the Monte Carlo frames with bnr ("ours") in the same command buffers, and writes into
# bnr-demo/: compare_n<N>.png (MC | BNDS | ours | reference, with zoomed insets), spectra_n<N>.png,
# the EXRs and metrics.json; the metrics table goes to stdout. The converged reference is rendered
# by the same tracer once and cached in bnr-demo/cache/.
# Extra arguments go to `bnr_pathtracer compare` (see --help), e.g. --scene fog --spp 4,16,64.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build --target bnr_pathtracer
# The first Vulkan device runs it: on a machine without a GPU, Mesa's lavapipe (CPU).
./build/examples/pathtracer/bnr_pathtracer compare --out bnr-demo "$@"
