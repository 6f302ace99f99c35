#!/usr/bin/env bash
# The whole test suite built with AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer on),
# on lavapipe with the validation layer (docs/reliability.md, "Sanitizers"). A sanitizer report
# fails its test: UBSan is fatal (-fno-sanitize-recover), ASan and LSan exit non-zero.
#   scripts/test-sanitizers.sh [BUILD_DIR]     (default build-asan)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
bash scripts/install-deps.sh
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBNR_SANITIZE=address,undefined \
  -DBNR_WARNINGS_AS_ERRORS=ON -DBNR_BUILD_VIEWER=OFF
cmake --build "$build"
build=$(cd "$build" && pwd)  # absolute from here on (BUILD_DIR may be given either way)

supp="$PWD/scripts/sanitizers"
# keep_vulkan_loaded.c says why it is preloaded; it is plain C, no sanitizer, so that it can go into
# every process the tests start (cmake -P, sh, python). The ASan runtime then is not the first
# library in the list, which ASan would refuse by default (verify_asan_link_order=0).
cc -shared -fPIC -O1 -o "$build/keep_vulkan_loaded.so" "$supp/keep_vulkan_loaded.c" -ldl
export LD_PRELOAD="$build/keep_vulkan_loaded.so"
# detect_leaks: LeakSanitizer at exit. halt_on_error / abort_on_error: the first report ends the
# process with a failure. Vulkan's loader and Mesa's lavapipe are not built with the sanitizers:
# the suppressions name only their leaks (lsan.supp says why for each), never bnr's.
export ASAN_OPTIONS="verify_asan_link_order=0:detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
ctest --test-dir "$build" --output-on-failure -j2
