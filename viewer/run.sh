#!/usr/bin/env bash
# Builds the viewer (installing what is missing) and starts it; arguments go to bnr_viewer, e.g.
#   bash viewer/run.sh --scene cornell --size 256
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build --target bnr_viewer
exec build/viewer/bnr_viewer "$@"
