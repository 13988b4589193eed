#!/usr/bin/env bash
# Builds the libFuzzer harnesses of test/fuzz with clang (ASan + UBSan) into build_fuzz/ and
# runs each for a bounded time (as many at once as there are cores), starting from the
# committed seeds (test/fuzz/corpus/<name>) plus what earlier runs found
# (build_fuzz/corpus/<name>). Fails on any finding (crash, sanitizer report, broken
# invariant, timeout, out-of-memory) and names the input it wrote
# (build_fuzz/artifacts/); replay one with `build_fuzz/fuzz_<name> FILE`.
# The file readers' harnesses (pcd, kitti) run half as long each, one after the other next to
# the third cloud harness, so on two cores the run takes as long as three harnesses did; with
# ../shared/data present their seeds also include cuts of real scans (make_file_seeds).
# Ends with one line per harness: execs, execs/s, coverage (cov: edges, ft: features).
# Usage: scripts/fuzz.sh [SECONDS_PER_HARNESS]   (default 60)
#        scripts/fuzz.sh --coverage   line coverage of src/core, the nodelet's per-cloud code and
#                                     the file readers reached by the corpus (seeds +
#                                     build_fuzz/corpus), with llvm-cov-14 (installs llvm-14)
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."

HARNESSES=(detector cloud_msg wire pcd kitti)
HALF_TIME=" pcd kitti "  # the file readers: half the time each
./scripts/install_deps.sh "$([[ "${1:-}" == "--coverage" ]] && echo --fuzz-coverage || echo --fuzz)"
CXX_BIN=$(command -v clang++-14 || command -v clang++)

if [[ "${1:-}" == "--coverage" ]]; then
  COV_DIR=build_fuzz_cov
  cmake -S test/fuzz -B "$COV_DIR" -DCMAKE_CXX_COMPILER="$CXX_BIN" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DHFSD_FUZZ_COVERAGE=ON > "$COV_DIR.cmake.log" 2>&1 || { cat "$COV_DIR.cmake.log"; exit 1; }
  cmake --build "$COV_DIR" -j2 --target "${HARNESSES[@]/#/fuzz_}"
  for h in "${HARNESSES[@]}"; do
    mkdir -p build_fuzz/corpus/$h
    LLVM_PROFILE_FILE="$COV_DIR/$h.profraw" "$COV_DIR/fuzz_$h" -runs=0 build_fuzz/corpus/$h test/fuzz/corpus/$h \
      > "$COV_DIR/$h.log" 2>&1
    llvm-profdata-14 merge -sparse "$COV_DIR/$h.profraw" -o "$COV_DIR/$h.profdata"
    echo "fuzz: line coverage of $h's corpus ($(ls build_fuzz/corpus/$h test/fuzz/corpus/$h | wc -l) inputs):"
    llvm-cov-14 report "$COV_DIR/fuzz_$h" -instr-profile="$COV_DIR/$h.profdata" src/core src/ros/cloud_conversion.cpp \
      src/ros/nodelet_cloud.cpp src/ros/nodelet_outputs.cpp src/ros/grid_conversion.cpp src/io src/pcl/pcd_check.cpp |
      sed 's/^/  /'
  done
  exit 0
fi

SECONDS_PER=${1:-60}
BUILD_DIR=build_fuzz
cmake -S test/fuzz -B "$BUILD_DIR" -DCMAKE_CXX_COMPILER="$CXX_BIN" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  > "$BUILD_DIR.cmake.log" 2>&1 || { cat "$BUILD_DIR.cmake.log"; exit 1; }
cmake --build "$BUILD_DIR" -j2 --target "${HARNESSES[@]/#/fuzz_}" make_file_seeds

# Seeds cut from real scans, when the dev data is there (not committed: the data's licence).
SEEDS_DIR="$BUILD_DIR/seeds"
rm -rf "$SEEDS_DIR"
mkdir -p "$SEEDS_DIR/pcd" "$SEEDS_DIR/kitti"
if [[ -d ../shared/data ]]; then
  "$BUILD_DIR/make_file_seeds" "$SEEDS_DIR" ../shared/data > /dev/null 2>&1 || echo "fuzz: make_file_seeds failed; committed seeds only"
fi

# A harness's run time: SECONDS_PER, half of it for the file readers.
seconds_of() { [[ "$HALF_TIME" == *" $1 "* ]] && echo $(( (SECONDS_PER + 1) / 2 )) || echo "$SECONDS_PER"; }

# One harness: its exit status goes to $BUILD_DIR/fuzz_<name>.status.
run_harness() {
  local h=$1 status=0 extra=()
  [[ -d "$SEEDS_DIR/$h" ]] && extra=("$SEEDS_DIR/$h")
  # -max_len 64 KiB: a few thousand points, enough for every layout; -rss_limit_mb: a bigger
  # footprint is reported as a finding (the harnesses cap the image at 2^18 pixels).
  "$BUILD_DIR/fuzz_$h" -max_total_time="$(seconds_of "$h")" -max_len=65536 -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$BUILD_DIR/artifacts/$h-" \
    "$BUILD_DIR/corpus/$h" "test/fuzz/corpus/$h" "${extra[@]}" > "$BUILD_DIR/fuzz_$h.log" 2>&1 || status=$?
  echo "$status" > "$BUILD_DIR/fuzz_$h.status"
}

# As many harnesses at a time as there are cores (each is single-threaded).
JOBS=$(nproc 2>/dev/null || echo 1)
mkdir -p "$BUILD_DIR/artifacts"
for h in "${HARNESSES[@]}"; do
  mkdir -p "$BUILD_DIR/corpus/$h"
  rm -f "$BUILD_DIR/fuzz_$h.status"
  while (( $(jobs -rp | wc -l) >= JOBS )); do wait -n || true; done
  echo "fuzz: $h for $(seconds_of "$h") s (log: $BUILD_DIR/fuzz_$h.log)"
  run_harness "$h" &
done
wait

rc=0
summary=()
for h in "${HARNESSES[@]}"; do
  log="$BUILD_DIR/fuzz_$h.log"
  status=$(cat "$BUILD_DIR/fuzz_$h.status" 2>/dev/null || echo "?")
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  cov=$(sed -n 's/.* cov: \([0-9]*\) ft: \([0-9]*\).*/cov \1 ft \2/p' <<< "$last")
  if [[ "$status" != 0 ]]; then
    rc=1
    grep -E 'ERROR|SUMMARY|runtime error|invariant failed|Test unit written|deadly signal' "$log" | head -20 || true
    summary+=("fuzz: $h FAILED (exit $status) after ${execs:-?} execs; see $log")
  else
    summary+=("fuzz: $h ok: ${execs} execs, ${rate} execs/s, ${cov}, corpus $(ls "$BUILD_DIR/corpus/$h" | wc -l) files")
  fi
done
printf '%s\n' "${summary[@]}"
exit "$rc"
