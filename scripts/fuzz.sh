#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang (AddressSanitizer + UndefinedBehaviorSanitizer, coverage in
# every facsmap library) and runs each for a bounded time over the project's seed corpora (fuzz_make_seeds, the
# hand-written tests/fuzz/seeds/ and every tests/fuzz/regressions/ input). Prints executions and executions per second
# per target, and fails on the first crash, leak, sanitizer report, hang (-timeout) or run past -rss_limit_mb, naming
# the input that caused it: fix the bug, then keep that input under tests/fuzz/regressions/<target>/ (the plain
# build replays it in ctest as fuzz_replay_<target>).
# Usage: scripts/fuzz.sh [BUILD_DIR [SECONDS_PER_TARGET [TARGET...]]]   (default build-fuzz, 60 s, every target)
# FACSMAP_FUZZ_RUNS=N runs each target for N executions instead of a time (the 10-million campaign outside CI).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build-fuzz}"
seconds="${2:-60}"
shift $(($# > 2 ? 2 : $#))
targets=("$@")
((${#targets[@]})) || targets=(obj ply landmarks recipe manifest rig rig_payload)

cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -gline-tables-only" -DFACSMAP_FUZZ=ON \
  -DFACSMAP_SANITIZE_ADDRESS=ON -DFACSMAP_SANITIZE_UNDEFINED=ON \
  -DFACSMAP_BUILD_ENGINE=OFF -DFACSMAP_BUILD_SAMPLES=OFF -DFACSMAP_BUILD_TESTS=OFF >/dev/null
cmake --build "$build" --parallel "$(nproc)" --target fuzz_make_seeds "${targets[@]/#/fuzz_}"

seeds="$build/fuzz-seeds"
rm -rf "$seeds"
"$build/tests/fuzz/fuzz_make_seeds" "$seeds"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
total=0
for t in "${targets[@]}"; do
  corpus="$build/fuzz-corpus/$t" artifacts="$build/fuzz-artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  inputs=("$seeds/$t")
  for extra in seeds regressions; do
    [[ -d "$here/tests/fuzz/$extra/$t" ]] && inputs+=("$here/tests/fuzz/$extra/$t")
  done
  log="$build/fuzz-$t.log"
  if [[ -n "${FACSMAP_FUZZ_RUNS:-}" ]]; then
    bound=(-runs="$FACSMAP_FUZZ_RUNS")
    echo "fuzz $t: $FACSMAP_FUZZ_RUNS executions" >&2
  else
    bound=(-max_total_time="$seconds")
    echo "fuzz $t: ${seconds} s" >&2
  fi
  # A fixed libFuzzer seed (FACSMAP_FUZZ_SEED, default 1) so that a CI failure can be rerun; 0 takes the time.
  if ! "$build/tests/fuzz/fuzz_$t" -seed="${FACSMAP_FUZZ_SEED:-1}" "${bound[@]}" -timeout=10 \
    -rss_limit_mb=2048 -max_len=65536 \
    -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" "${inputs[@]}" >"$log" 2>&1; then
    grep -E "ERROR|SUMMARY|Test unit written|==[0-9]+==" "$log" | head -20 >&2
    echo "fuzz $t: FAILED (log $log; inputs in $artifacts): fix it, then add the input to tests/fuzz/regressions/$t/" >&2
    exit 1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  echo "fuzz $t: $runs executions, $rate per second, corpus $(find "$corpus" -type f | wc -l) inputs, no crash" >&2
  total=$((total + runs))
done
echo "fuzz: ${#targets[@]} targets, $total executions, no crash" >&2
