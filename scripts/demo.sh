#!/usr/bin/env bash
# The main job on the built-in default: builds bnr, renders the built-in scene at a few sample
# counts, reconstructs it, writes EXRs, side-by-side PNGs and a metrics table into bnr-demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build --target bnr_cli
./build/examples/cli/bnr demo --out bnr-demo "$@"
