#!/usr/bin/env bash
# The quality suite of docs/results.md, from one command:
#   1. the example path tracer's four scenes at 128 x 128, N = 1, 4, 16, 64, with and without the
#      emission inputs, against references of the same tracer (scripts/pathtracer/run_all.sh);
#   2. the Mitsuba 3 renders (skipped when Python cannot import mitsuba): rendered where missing
#      (scripts/mitsuba/render_scenes.py skips what exists), then scored by evaluate.py (which
#      runs `bnr reconstruct` and `bnr analyze` on every frame) for four configurations: the
#      defaults and the poster's method as stated, each with and without the emission inputs;
#      then, on the first set, the bias over 16 seeds at N = 4 (scripts/mitsuba/bias.py, which
#      renders seeds 4..15 into <scene>/bias/ the first time).
# Usage: bash scripts/quality_suite.sh [OUT]        (default OUT=quality-results)
# Environment:
#   RENDERS_ROOT  where the Mitsuba render folders are or go (default OUT/mitsuba)
#   MITSUBA_SETS  "folder:size:scenes:reference spp ..." (default below: 256² for four scenes,
#                 512² for two, 1024² for one; renders take hours on 2 cores the first time)
#   SKIP_PATHTRACER=1 / SKIP_MITSUBA=1 to run one half only; SKIP_BIAS=1 skips the bias.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-quality-results}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
renders_root="${RENDERS_ROOT:-$out/mitsuba}"
sets="${MITSUBA_SETS:-renders:256:cornell,fog,caustics,textures:8192 renders512:512:cornell,textures:4096 renders1024:1024:cornell:1024}"
for exe in "$root/build/examples/cli/bnr" "$root/build/examples/pathtracer/bnr_pathtracer"; do
  [[ -x "$exe" ]] || { echo "build first: cmake --build build ($exe is missing)" >&2; exit 1; }
done
export VK_DRIVER_FILES="${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}"

if [[ "${SKIP_PATHTRACER:-0}" != 1 ]]; then
  echo "== 1. example path tracer"
  bash "$root/scripts/pathtracer/run_all.sh" "$out/pathtracer" | tee "$out/pathtracer.md"
fi

if [[ "${SKIP_MITSUBA:-0}" != 1 ]]; then
  if ! python3 -c "import mitsuba" 2>/dev/null; then
    echo "== 2. Mitsuba part skipped: python3 cannot import mitsuba (pip install mitsuba numpy)"
    exit 0
  fi
  echo "== 2. Mitsuba 3 renders"
  tables=()
  for set in $sets; do
    IFS=: read -r folder size scenes spp_ref <<<"$set"
    dir="$renders_root/$folder"
    echo "-- $dir: ${size}x${size}, scenes $scenes, references $spp_ref spp"
    nice -n 10 python3 "$root/scripts/mitsuba/render_scenes.py" --scenes "$scenes" --size "$size" \
      --spp-ref "$spp_ref" --extra-seeds-all-n --out "$dir" | tail -n 3
    eval_dir="$out/eval_$folder"
    mkdir -p "$eval_dir"
    for config in "default:" "default_noemission:--no-emission" "poster:--settings poster" \
                  "poster_noemission:--settings poster --no-emission"; do
      name="${config%%:*}" opts="${config#*:}"
      emission_flag=() extra=()
      if [[ "$opts" == *--no-emission* ]]; then emission_flag=(--no-emission); fi
      if [[ "$opts" == *poster* ]]; then extra=(--extra "--settings poster"); fi
      python3 "$root/scripts/mitsuba/evaluate.py" --renders "$dir" --scenes "$scenes" "${emission_flag[@]}" \
        "${extra[@]}" --work "$eval_dir/work_$name" --json "$eval_dir/$name.json" > "$eval_dir/$name.md"
    done
    python3 "$root/scripts/mitsuba/config_table.py" --bars "ours=$eval_dir/default.json" \
      "ours, no emission inputs=$eval_dir/default_noemission.json" "poster=$eval_dir/poster.json" \
      "poster, no emission inputs=$eval_dir/poster_noemission.json" > "$eval_dir/table.md"
    tables+=("$eval_dir/table.md")
    if [[ "${SKIP_BIAS:-0}" != 1 && -z "${bias_done:-}" ]]; then
      python3 "$root/scripts/mitsuba/bias.py" --renders "$dir" --scenes "$scenes" --n 4 --seeds 16 \
        --json "$eval_dir/bias_n4.json" > "$eval_dir/bias_n4.md"
      tables+=("$eval_dir/bias_n4.md")
      bias_done=1
    fi
  done
  for t in "${tables[@]}"; do echo; echo "### $t"; cat "$t"; done | tee "$out/mitsuba.md"
fi
