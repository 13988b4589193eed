#!/usr/bin/env bash
# Builds hfsd and runs every test (gtest unit tests and rostest integration tests).
# Ends with the line "N passed, N failed" counting test cases; exits non-zero on any
# failure or when no test ran.
# Usage: scripts/test.sh [--sanitize]   (--sanitize: ASan + UBSan build in build/sanitize/)
set -uo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."

BUILD_DIR=build
BUILD_ARGS=()
if [[ "${1:-}" == "--sanitize" ]]; then
  BUILD_DIR=build/sanitize
  BUILD_ARGS=(--sanitize)
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # Debian's nodelet manager (/usr/lib/nodelet/nodelet) is not built with ASan and refuses to
  # dlopen our ASan-built plugin ("ASan runtime does not come first"): manager.test and
  # hfsd.launch start it with the runtime preloaded. In-process tests need nothing.
  HFSD_MANAGER_PREFIX="env LD_PRELOAD=$(readlink -f "$(gcc -print-file-name=libasan.so)")"
  export HFSD_MANAGER_PREFIX
  # ASan runs the nodelet ~10x slower: a shorter soak (RSS growth is not checked under ASan).
  export HFSD_SOAK_CLOUDS=${HFSD_SOAK_CLOUDS:-2000} HFSD_SOAK_MT_CLOUDS=${HFSD_SOAK_MT_CLOUDS:-300}
  echo "test: sanitize pass: manager preloaded with ASan ($HFSD_MANAGER_PREFIX), soak of $HFSD_SOAK_CLOUDS clouds"
fi

./scripts/build.sh "${BUILD_ARGS[@]}" || { echo "test: build failed"; echo "0 passed, 1 failed"; exit 1; }
JOBS=$(nproc 2>/dev/null || echo 2)
cmake --build "$BUILD_DIR" --target tests -j"$JOBS" || { echo "test: building tests failed"; echo "0 passed, 1 failed"; exit 1; }

# setup.bash reads unset variables: relax -u while sourcing it.
set +u
# shellcheck disable=SC1091
source "$(scripts/build.sh --devel-of "$BUILD_DIR")/setup.bash"
set -u
# rostest starts its own master; a private port keeps parallel runs apart.
export ROS_MASTER_URI="http://localhost:$((20000 + RANDOM % 20000))"
export ROS_HOME="$PWD/$BUILD_DIR/ros_home"
rm -rf "$BUILD_DIR/test_results" "$ROS_HOME/log"
# -j1: tests measure nothing about time, but rostests start masters and must not overlap.
# Show results, failures and every skip with its reason (the line after gtest's "Skipped";
# pytest's summary and its "SKIPPED [n] ...: reason" lines).
# A failing test does not fail make (catkin's run_tests.py writes its JUnit file and returns
# 0); make itself failing means the run stopped early (a hung or killed test, a broken
# target) and the tests after it wrote no results, so it counts as a failure.
make -C "$BUILD_DIR" run_tests -j1 2>&1 | tee "$BUILD_DIR/run_tests.log" |
  awk '/^\[( +OK|  FAILED|  SKIPPED|  PASSED|==========)/ || /FAIL|Failure|error:/ {print; next}
       /^=+ .*(passed|failed|skipped).* in [0-9.]+s/ || /^SKIPPED \[/ {print; next}
       /: Skipped$/ {print; getline; print "    skip reason: " $0}'
make_rc=${PIPESTATUS[0]}

echo
catkin_test_results "$BUILD_DIR/test_results"
results_rc=$?

# Count test cases over all JUnit files (gtest and rostest both write them).
read -r passed failed skipped < <(/usr/bin/python3 - "$BUILD_DIR/test_results" <<'PY'
import sys, pathlib, xml.etree.ElementTree as ET
p = f = s = 0
for x in pathlib.Path(sys.argv[1]).rglob("*.xml"):
    try:
        root = ET.parse(x).getroot()
    except ET.ParseError:
        f += 1
        continue
    for tc in root.iter("testcase"):
        bad = tc.findall("failure") + tc.findall("error")
        if bad:
            f += 1
            # The failures' own words (gtest's assertion messages), so a CI log says why.
            print(f"test: {x.name}: {tc.get('classname')}.{tc.get('name')} failed:", file=sys.stderr)
            for b in bad[:10]:
                text = b.text or b.get("message") or ""
                for line in text.strip().splitlines()[:12]:
                    print("    " + line, file=sys.stderr)
        elif tc.find("skipped") is not None or tc.get("status") == "notrun" or tc.get("result") == "skipped":
            s += 1
        else:
            p += 1
print(p, f, s)
PY
)
# A sanitizer report after a test's results were written (LeakSanitizer at exit) or in a
# node that is not a test (the manager, hfsd_replay) fails no JUnit file: look for them.
if [[ "$BUILD_DIR" == build/sanitize ]]; then
  reports=$(grep -rlE "ERROR: (Address|Leak)Sanitizer|runtime error:" "$BUILD_DIR/run_tests.log" "$ROS_HOME/log" 2>/dev/null || true)
  if [[ -n "$reports" ]]; then
    echo "test: sanitizer reports in:"
    sed 's/^/  /' <<< "$reports"
    # the whole first report: where it happened, where the memory was freed
    grep -rhE -A60 "ERROR: (Address|Leak)Sanitizer|runtime error:" $reports | head -150
    failed=$((failed + 1))
  else
    echo "test: no sanitizer report in the test output and ROS logs"
  fi
fi

if [[ "$make_rc" -ne 0 ]]; then
  echo "test: make run_tests stopped early (exit $make_rc): the tests after that point did not run"
  failed=$((failed + 1))
fi

rc=0
if [[ "$results_rc" -ne 0 || "$failed" -ne 0 ]]; then
  echo "test: FAILED"
  rc=1
elif [[ "$passed" -eq 0 ]]; then
  echo "test: no test ran"
  rc=1
fi
echo "${passed} passed, ${failed} failed, ${skipped} skipped"
exit "$rc"
