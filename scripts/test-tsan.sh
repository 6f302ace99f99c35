#!/usr/bin/env bash
# ThreadSanitizer (docs/reliability.md, "Sanitizers"): the viewer's worker thread for one run of its
# automation mode under Xvfb, and the thread tests of the library (two Reconstructors run() and
# record() from two threads; one Reconstructor refusing a second thread). Any report fails.
#   scripts/test-tsan.sh [BUILD_DIR]     (default build-tsan)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-tsan}
bash scripts/install-deps.sh
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBNR_SANITIZE=thread \
  -DBNR_WARNINGS_AS_ERRORS=ON -DBNR_BUILD_PYTHON=OFF
cmake --build "$build" --target bnr_viewer bnr_gpu_tests bnr_embedding_tests
build=$(cd "$build" && pwd)  # absolute from here on (BUILD_DIR may be given either way)
# halt_on_error: the first report fails the run. Mesa's lavapipe and the X libraries are not
# instrumented: ignore_noninstrumented_modules and tsan.supp, which says why for each. The loader
# must not unload lavapipe while TSan tracks it (keep_vulkan_loaded.c).
cc -shared -fPIC -O1 -o "$build/keep_vulkan_loaded.so" scripts/sanitizers/keep_vulkan_loaded.c -ldl
export LD_PRELOAD="$build/keep_vulkan_loaded.so"
export TSAN_OPTIONS="ignore_noninstrumented_modules=1:halt_on_error=1:exitcode=66:second_deadlock_stack=1:suppressions=$PWD/scripts/sanitizers/tsan.supp"
export VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
export MESA_SHADER_CACHE_DIR="$build/mesa-shader-cache"
"$build/tests/bnr_gpu_tests" --gtest_filter='Threads.*'
"$build/tests/bnr_embedding_tests"
out="$build/tsan-viewer"
mkdir -p "$out"
# The viewer renders progressively on its worker thread while the main thread draws and reconstructs;
# a sigma0 change mid-run exercises the hand-over between them.
xvfb-run -a -s '-screen 0 1280x720x24' "$build/viewer/bnr_viewer" --validation --window 320x160 --hide-ui --exit \
  --scene cornell --size 96 --frames 24 --sigma0 10 --sigma0-change 20 | tee "$out/log.txt"
grep -Eq '^sigma0 change on screen after [0-9]+ ms' "$out/log.txt" || { echo "FAIL: the viewer did not finish its run"; exit 1; }
echo "ThreadSanitizer: no report"
