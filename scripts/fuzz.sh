#!/usr/bin/env bash
# Builds the libFuzzer harnesses of test/fuzz with clang (ASan + UBSan) into build_fuzz/ and
# runs each for a bounded time, starting from the committed seeds (test/fuzz/corpus/<name>)
# plus what earlier runs found (build_fuzz/corpus/<name>). Fails on any finding (crash,
# sanitizer report, broken invariant, timeout, out-of-memory) and names the input it wrote
# (build_fuzz/artifacts/); replay one with `build_fuzz/fuzz_<name> FILE`.
# Ends with one line per harness: execs, execs/s, coverage (cov: edges, ft: features).
# Usage: scripts/fuzz.sh [SECONDS_PER_HARNESS]   (default 60)
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."

SECONDS_PER=${1:-60}
BUILD_DIR=build_fuzz
HARNESSES=(detector cloud_msg)

./scripts/install_deps.sh --fuzz
CXX_BIN=$(command -v clang++-14 || command -v clang++)
cmake -S test/fuzz -B "$BUILD_DIR" -DCMAKE_CXX_COMPILER="$CXX_BIN" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  > "$BUILD_DIR.cmake.log" 2>&1 || { cat "$BUILD_DIR.cmake.log"; exit 1; }
cmake --build "$BUILD_DIR" -j2 --target "${HARNESSES[@]/#/fuzz_}"

rc=0
summary=()
mkdir -p "$BUILD_DIR/artifacts"
for h in "${HARNESSES[@]}"; do
  mkdir -p "$BUILD_DIR/corpus/$h"
  log="$BUILD_DIR/fuzz_$h.log"
  echo "fuzz: $h for ${SECONDS_PER} s (log: $log)"
  # -max_len 64 KiB: a few thousand points, enough for every layout; -rss_limit_mb: a bigger
  # footprint is reported as a finding (the harness caps the image at 2^18 pixels).
  set +e
  "$BUILD_DIR/fuzz_$h" -max_total_time="$SECONDS_PER" -max_len=65536 -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$BUILD_DIR/artifacts/$h-" \
    "$BUILD_DIR/corpus/$h" "test/fuzz/corpus/$h" > "$log" 2>&1
  status=$?
  set -e
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  cov=$(sed -n 's/.* cov: \([0-9]*\) ft: \([0-9]*\).*/cov \1 ft \2/p' <<< "$last")
  if [[ $status -ne 0 ]]; then
    rc=1
    grep -E 'ERROR|SUMMARY|runtime error|invariant failed|Test unit written|deadly signal' "$log" | head -20 || true
    summary+=("fuzz: $h FAILED (exit $status) after ${execs:-?} execs; see $log")
  else
    summary+=("fuzz: $h ok: ${execs} execs, ${rate} execs/s, ${cov}, corpus $(ls "$BUILD_DIR/corpus/$h" | wc -l) files")
  fi
done
printf '%s\n' "${summary[@]}"
exit "$rc"
