#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang-14, AddressSanitizer + UndefinedBehaviorSanitizer)
# in build-fuzz/ and runs each one: first over its saved findings (tests/fuzz/regressions/<target>/,
# each file run once), then for RUNS executions starting from a copy of its seeds
# (tests/fuzz/corpus/<target>/ copied into build-fuzz/corpus-seed<SEED>/<target>/, or with
# BNR_FUZZ_SEED=0 into build-fuzz/corpus/<target>/, kept between runs; libFuzzer adds what it finds
# there and the committed corpus is never changed), with the dictionary tests/fuzz/corpus/<target>.dict.
#
#   scripts/fuzz.sh [RUNS]   RUNS executions per target (default 20000; 1000000 for a long run)
#   scripts/fuzz.sh --seeds  rewrites the seeds in tests/fuzz/corpus/<target>/ (fuzz_make_seeds)
#
# Prints per target the executions, exec/s and "no finding" or the saved input; exits 1 on any
# finding (a crash file lands in build-fuzz/fuzz-artifacts/<target>/; replay it with
# build-fuzz/tests/fuzz/<target> FILE, and add it to tests/fuzz/regressions/<target>/ once fixed).
# Environment: BNR_FUZZ_BUILD (build folder), BNR_FUZZ_TARGETS (a space-separated subset),
# BNR_FUZZ_JOBS (targets run at once, default 2), BNR_FUZZ_SEED (libFuzzer's -seed, default 1).
# The fixed seed (with the measures below) makes a run repeat input for input in one checkout, so a
# finding can be replayed; another checkout's paths and environment still make it sample other
# inputs (docs/reliability.md). Long runs that explore should take BNR_FUZZ_SEED=0 (libFuzzer picks
# one and prints it in the log).
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${BNR_FUZZ_BUILD:-$root/build-fuzz}
all_targets=(fuzz_exr_reader fuzz_channel_layout fuzz_mask_loader fuzz_cli_options)
read -r -a targets <<< "${BNR_FUZZ_TARGETS:-${all_targets[*]}}"

mode=run
runs=20000
case "${1:-}" in
  "") ;;
  --seeds) mode=seeds ;;
  -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
  *)
    if ! [[ "$1" =~ ^[1-9][0-9]*$ ]]; then
      echo "usage: scripts/fuzz.sh [RUNS | --seeds]" >&2
      exit 2
    fi
    runs=$1 ;;
esac

# clang-14 and libFuzzer (libclang-rt-14-dev), with whatever else of bnr's packages is missing.
bash "$root/scripts/install-deps.sh" clang-14 libclang-rt-14-dev

start=$(date +%s)
mkdir -p "$build"
log="$build/fuzz-configure.log"
nice cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DBNR_FUZZ=ON -DBNR_SANITIZE=address,undefined \
  -DBNR_BUILD_TESTS=OFF -DBNR_BUILD_VIEWER=OFF -DBNR_BUILD_PYTHON=OFF > "$log" 2>&1 || { cat "$log"; exit 1; }
if [ "$mode" = seeds ]; then
  nice cmake --build "$build" -j2 --target fuzz_make_seeds
  for t in "${all_targets[@]}"; do rm -rf "$root/tests/fuzz/corpus/$t"; done
  "$build/tests/fuzz/fuzz_make_seeds" "$root/tests/fuzz/corpus"
  du -sh "$root"/tests/fuzz/corpus/*/
  exit 0
fi
nice cmake --build "$build" -j2 --target "${targets[@]}"
echo "build: $(( $(date +%s) - start )) s"

# -timeout: an input running longer than 10 s is a finding (a hang). -rss_limit_mb: resident memory.
# -malloc_limit_mb: a single allocation above 512 MiB is a finding; the inputs are at most 4 KiB
# (libFuzzer's default -max_len), so no valid one needs that much.
seed=${BNR_FUZZ_SEED:-1}
if ! [[ "$seed" =~ ^[0-9]+$ ]]; then
  echo "BNR_FUZZ_SEED must be a non-negative integer (0: libFuzzer picks one), not '$seed'" >&2
  exit 2
fi
flags=(-timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 -reload=0)
# The seed alone does not make a run repeat: with address-space randomisation some paths (in
# OpenEXR) depend on where buffers land, and the runs part after a few dozen inputs. Without it
# (setarch -R, where the kernel or container allows it) and without rereading the corpus folder
# on a timer (-reload=0) they repeat input for input.
fixed_addresses=()
if [ "$seed" != 0 ] && setarch -R true 2>/dev/null; then fixed_addresses=(setarch -R); fi
# Allocation and free stacks of 4 frames (instead of 30) halve the time AddressSanitizer spends in
# the allocation-heavy targets; set ASAN_OPTIONS for full stacks when replaying a finding.
export ASAN_OPTIONS=${ASAN_OPTIONS:-malloc_context_size=4}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
logs="$build/fuzz-logs"
mkdir -p "$logs"

# One target: its regressions, then the fuzzing. The result line goes to $logs/<target>.result
# ("ok: ..." or "finding: ...").
fuzz_one() {
  local t=$1
  local bin="$build/tests/fuzz/$t" corpus="$build/corpus/$t" artifacts="$build/fuzz-artifacts/$t"
  local result="$logs/$t.result"
  rm -f "$result" "$logs/$t.log" "$logs/$t.regressions.log"
  # A fixed seed starts from the committed seeds alone, so that it repeats; seed 0 keeps growing
  # the corpus of earlier runs.
  if [ "$seed" != 0 ]; then corpus="$build/corpus-seed$seed/$t"; rm -rf "$corpus"; fi
  mkdir -p "$corpus" "$artifacts"
  local f
  for f in "$root/tests/fuzz/corpus/$t/"*; do [ -e "$corpus/${f##*/}" ] || cp "$f" "$corpus/"; done
  local extra=()
  if [ -f "$root/tests/fuzz/corpus/$t.dict" ]; then extra+=("-dict=$root/tests/fuzz/corpus/$t.dict"); fi

  # The saved findings: each file once.
  local regressions=()
  if [ -d "$root/tests/fuzz/regressions/$t" ]; then
    while IFS= read -r -d '' f; do regressions+=("$f"); done < <(find "$root/tests/fuzz/regressions/$t" -type f -print0 | sort -z)
  fi
  if [ ${#regressions[@]} -gt 0 ]; then
    if ! nice "$bin" "${flags[@]}" "${regressions[@]}" > "$logs/$t.regressions.log" 2>&1; then
      echo "finding: $t: a regression input fails again (log: $logs/$t.regressions.log)" > "$result"
      return
    fi
    echo "$t: ${#regressions[@]} regression inputs pass"
  fi

  local t0 rc=0
  t0=$(date +%s)
  # fuzz_cli_options works in an empty folder named by its pid; a fixed seed gives it a fixed one,
  # since its path's bytes reach libFuzzer's comparison hooks (and so the mutations).
  local workdir=""
  if [ "$t" = fuzz_cli_options ] && [ "$seed" != 0 ]; then workdir="/tmp/bnr-fuzz-cli-seed$seed"; fi
  BNR_FUZZ_WORKDIR=$workdir nice "${fixed_addresses[@]}" "$bin" "${flags[@]}" "${extra[@]}" -seed="$seed" -runs="$runs" -print_final_stats=1 -artifact_prefix="$artifacts/" \
    "$corpus" > "$logs/$t.log" 2>&1 || rc=$?
  local secs=$(( $(date +%s) - t0 )) line
  stat_of() { sed -n "s/^stat::$1: *//p" "$logs/$t.log" | tail -n 1; }
  line="$t: $(stat_of number_of_executed_units) executions in ${secs} s ($(stat_of average_exec_per_sec) exec/s,"
  line+=" $(stat_of new_units_added) new inputs, peak RSS $(stat_of peak_rss_mb) MB,"
  line+=" seed $(sed -n 's/^INFO: Seed: *//p' "$logs/$t.log" | head -n 1))"
  if [ "$rc" -eq 0 ]; then
    echo "ok: $line: no finding" > "$result"
  else
    local crash
    crash=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$logs/$t.log" | tail -n 1)
    echo "finding: $line: FINDING (exit $rc): ${crash:-see $logs/$t.log}" > "$result"
  fi
}

# Two targets at a time (the CPUs of a small machine), each single-threaded; the slowest
# (fuzz_cli_options, the last) first.
jobs_max=${BNR_FUZZ_JOBS:-2}
for (( i = ${#targets[@]} - 1; i >= 0; i-- )); do
  t=${targets[i]}
  while [ "$(jobs -rp | wc -l)" -ge "$jobs_max" ]; do wait -n || true; done
  fuzz_one "$t" &
done
wait

# A target that crashed leaves its input file (tests/fuzz/fuzz_support.hpp: TempFile) or its empty
# working folder (fuzz_cli_options) behind.
for f in /dev/shm/bnr-fuzz-*-*.exr "${TMPDIR:-/tmp}"/bnr-fuzz-*-*.exr; do
  pid=${f##*-}
  pid=${pid%.exr}
  if [ -f "$f" ] && [[ "$pid" =~ ^[0-9]+$ ]] && ! kill -0 "$((10#$pid))" 2>/dev/null; then rm -f "$f"; fi
done
for d in "${TMPDIR:-/tmp}"/bnr-fuzz-cli-*; do
  pid=${d#*/bnr-fuzz-cli-}
  if [ -d "$d" ] && [[ "$pid" =~ ^[0-9]+$ ]] && ! kill -0 "$((10#$pid))" 2>/dev/null; then rmdir "$d" 2>/dev/null || true; fi
done

findings=0
summary=()
for t in "${targets[@]}"; do
  r=$(cat "$logs/$t.result" 2>/dev/null || echo "finding: $t: no result (see $logs/$t.log)")
  summary+=("${r#*: }")
  if [[ "$r" == finding:* ]]; then
    findings=$((findings + 1))
    for l in "$logs/$t.regressions.log" "$logs/$t.log"; do
      if [ -f "$l" ] && grep -q "ERROR: \|finding: \|runtime error: " "$l"; then
        echo "--- $l"
        grep -v "^#[0-9]" "$l" | tail -n 40 || true
      fi
    done
  fi
done
echo
printf '%s\n' "${summary[@]}"
echo "total: $(( $(date +%s) - start )) s"
if [ "$findings" -gt 0 ]; then
  echo "$findings target(s) with findings"
  exit 1
fi
