#!/usr/bin/env bash
# The viewer's automation mode under Xvfb on lavapipe with validation (any message fails the run):
# the same render shown as split mc|ours, mc|mc and ours|ours, then the screenshots are compared
# (viewer_test_tool check-split), and an EXR input is loaded, reconstructed and exported. Each
# source is also reconstructed with --no-emission, which must change the reconstruction (the
# cornell light is directly visible: emission separation is on by default).
#   viewer_screenshot_test.sh VIEWER TEST_TOOL PATHTRACER OUT_DIR
set -euo pipefail
viewer=$1 tool=$2 pathtracer=$3 out=$4
rm -rf "$out"
mkdir -p "$out"
run_viewer() {
  # -a: a free display number (a second Xvfb on the same display would fail)
  xvfb-run -a -s '-screen 0 1280x720x24' "$viewer" --validation --window 320x160 --hide-ui --exit "$@"
}
common=(--scene cornell --size 128 --frames 16 --sigma0 10)
run_viewer "${common[@]}" --view split:mc,ours --screenshot "$out/mc_ours.png" --export-exr "$out/live_ours.exr" | tee "$out/log.txt"
# The per-pass GPU times of the last reconstruction are printed (and shown in the overlay).
grep -Eq '^bnr passes \(GPU ms\): prepare [0-9.]+; level 0 trial [0-9.]+;.* remap [0-9.]+;' "$out/log.txt" ||
  { echo "FAIL: the viewer did not print each pass's GPU time"; exit 1; }
run_viewer "${common[@]}" --view split:mc,mc --screenshot "$out/mc_mc.png"
run_viewer "${common[@]}" --view split:ours,ours --screenshot "$out/ours_ours.png"
"$tool" check-split "$out/mc_ours.png" "$out/mc_mc.png" "$out/ours_ours.png"
# The latency of a sigma0 change (live tuning): measured and printed, then the new reconstruction.
run_viewer --scene cornell --size 64 --frames 4 --sigma0 10 --sigma0-change 20 | tee "$out/sigma_change.txt"
grep -Eq '^sigma0 change on screen after [0-9]+ ms \(64x64, N = 4' "$out/sigma_change.txt" ||
  { echo "FAIL: the viewer did not report when the sigma0 change was on screen"; exit 1; }
run_viewer "${common[@]}" --no-emission --export-exr "$out/live_ours_no_emission.exr"
"$tool" exr-differ "$out/live_ours.exr" "$out/live_ours_no_emission.exr"

# EXR input: the path tracer's files (the CLI's generic layout), shown and exported.
"$pathtracer" --scene cornell --size 64 --spp 8 --out "$out/pt" --quiet > /dev/null
run_viewer --input "$out/pt/frame.exr" --gbuffer "$out/pt/gbuffer.exr" --spp 8 --frames 1 --view split:mc,ours \
  --screenshot "$out/exr.png" --export-exr "$out/exr_ours.exr"
test -s "$out/exr.png" && test -s "$out/exr_ours.exr"
# The path tracer's files carry emission.R/G/B + m2.emission.R/G/B and the G-buffer's converged
# emission: the viewer reconstructs them exactly as the path tracer did (its bnr.exr, same defaults).
"$tool" exr-differ "$out/exr_ours.exr" "$out/pt/bnr.exr" > /dev/null && { echo "FAIL: the viewer's EXR reconstruction differs from bnr.exr"; exit 1; }
run_viewer --input "$out/pt/frame.exr" --gbuffer "$out/pt/gbuffer.exr" --spp 8 --frames 1 --no-emission \
  --export-exr "$out/exr_ours_no_emission.exr"
"$tool" exr-differ "$out/exr_ours.exr" "$out/exr_ours_no_emission.exr"
echo "viewer screenshot test: passed"
