#!/usr/bin/env bash
# The first command to run: builds hfsd, starts a private ROS master, replays the simulated
# hall and yard scenes through hfsd/FreeSpaceNodelet (launch/demo.launch, headless), prints
# one line per cloud and writes bird's-eye images (ground green, obstacles red; *_grid.png: the
# free-space grid with the obstacle cluster boxes) to demo_out/.
# Everything it starts is stopped on exit.
#
# Usage: scripts/demo.sh [--data PATH] [--rviz] [--clouds N] [--no-build] [--build-dir DIR]
#   --data PATH   replay KITTI .bin / PCD files (a file or a directory, e.g. ../shared/data)
#                 instead of the simulated scenes; one PNG per cloud
#   --rviz        also save rviz screenshots of the hall (demo_out/rviz.png, rviz_grid.png: grid
#                 and cluster boxes from above) taken under Xvfb;
#                 installs rviz, xvfb, xauth and imagemagick when they are missing
#   --clouds N    clouds per scene (default 3; --data: default 6)
#   --no-build    use the existing build
#   --build-dir   build directory (default build)
#   --arg A:=V    pass an argument to launch/demo.launch (repeatable), e.g. --arg z:=0.6 for
#                 the sensor height above base_link, --arg method:=paper
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."
ROOT=$PWD

DATA=""
RVIZ=0
CLOUDS=""
BUILD=1
BUILD_DIR=build
OUT="$ROOT/demo_out"
LAUNCH_ARGS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --data) DATA="$(realpath "$2")"; shift ;;
    --rviz) RVIZ=1 ;;
    --clouds) CLOUDS="$2"; shift ;;
    --no-build) BUILD=0 ;;
    --build-dir) BUILD_DIR="$2"; shift ;;
    --arg) LAUNCH_ARGS+=("$2"); shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "demo: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
if [[ -n "$DATA" && ! -e "$DATA" ]]; then echo "demo: --data $DATA does not exist" >&2; exit 2; fi
CLOUDS=${CLOUDS:-$([[ -n "$DATA" ]] && echo 6 || echo 3)}
mkdir -p "$OUT"
DEVEL=$(bash scripts/build.sh --devel-of "$BUILD_DIR")  # devel/ for build/ (rosrun skips build/)

# ------------------------------------------------------------------ build
if [[ $BUILD == 1 ]]; then
  echo "demo: building (scripts/build.sh --build-dir $BUILD_DIR) ..."
  if [[ -x scripts/build.sh ]]; then
    ./scripts/build.sh --build-dir "$BUILD_DIR" > "$OUT/build.log" 2>&1 ||
      { tail -40 "$OUT/build.log"; echo "demo: build failed (log: demo_out/build.log)"; exit 1; }
  else
    { cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCATKIN_DEVEL_PREFIX="$DEVEL" &&
      cmake --build "$BUILD_DIR" -j2 --target hfsd_nodelet hfsd_replay hfsd_demo_monitor; } \
      > "$OUT/build.log" 2>&1 || { tail -40 "$OUT/build.log"; echo "demo: build failed"; exit 1; }
  fi
fi
if [[ $RVIZ == 1 ]] && ! { command -v rviz && command -v xvfb-run && command -v import && command -v xauth; } >/dev/null; then
  echo "demo: installing rviz xvfb xauth imagemagick ..."
  if [[ -x scripts/install_deps.sh ]]; then
    ./scripts/install_deps.sh --rviz > "$OUT/install.log" 2>&1 || { cat "$OUT/install.log"; exit 1; }
  else
    SUDO=$([[ $(id -u) == 0 ]] && echo "" || echo sudo)
    $SUDO apt-get update -qq > /dev/null
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq rviz xvfb xauth imagemagick > "$OUT/install.log" 2>&1 ||
      { cat "$OUT/install.log"; exit 1; }
  fi
fi

set +u
# shellcheck disable=SC1091
source "$DEVEL/setup.bash"
set -u

# ------------------------------------------------------------------ a private master
PORT=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$PORT"
export ROS_HOME="$OUT/ros_home"            # logs stay inside demo_out/
export ROSCONSOLE_STDOUT_LINE_BUFFERED=1    # node output appears as it happens
export ROSCONSOLE_FORMAT='[${severity}] ${message}'
rm -f "$OUT"/*.png

PIDS=()
cleanup() {
  local pid
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    pid=${PIDS[i]}
    kill -INT "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
  done
}
trap cleanup EXIT
trap 'exit 130' INT TERM

roscore -p "$PORT" > "$OUT/roscore.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do rosparam get /run_id > /dev/null 2>&1 && break; sleep 0.2; done
rosparam get /run_id > /dev/null 2>&1 || { echo "demo: roscore did not start (see $OUT/roscore.log)"; exit 1; }
echo "demo: ROS master at $ROS_MASTER_URI"

# Runs demo.launch until the monitor has seen the clouds; shows only the per-cloud lines.
run() {
  local name=$1; shift
  echo "demo: $name"
  timeout 150 roslaunch hfsd demo.launch out_dir:="$OUT" clouds:="$CLOUDS" "$@" > "$OUT/$name.log" 2>&1 &
  local pid=$!
  PIDS+=($pid)
  tail -n +1 -f --pid="$pid" "$OUT/$name.log" |
    sed -u -n -e 's/\x1b\[[0-9;]*m//g' -e "s/^\[ *INFO\] cloud [0-9.]* /  $name cloud /p" \
      -e '/^\[ *\(ERROR\|FATAL\)\]/p' -e '/^hfsd_[a-z_]*: /p' -e '/^monitor [^ ]*: done, /p'
  local rc=0
  wait "$pid" || rc=$?
  # roslaunch ends with 0 when the required replay dies or the monitor ends it after a
  # failure: look for the death.
  local died
  died=$(sed 's/\x1b\[[0-9;]*m//g' "$OUT/$name.log" | grep -o 'process has died \[pid [0-9]*, exit code [1-9-][0-9]*' |
    head -1 || true)
  if [[ $rc != 0 || -n $died ]]; then
    local why
    why=$(sed 's/\x1b\[[0-9;]*m//g' "$OUT/$name.log" | grep -m1 '^hfsd_[a-z_]*: ' || true)
    echo "demo: $name failed (${died:-exit $rc})${why:+: $why}; log: $OUT/$name.log" >&2
    exit 1
  fi
}

if [[ -n "$DATA" ]]; then
  run data data:="$DATA" "${LAUNCH_ARGS[@]}"
else
  run hall scene:=hall "${LAUNCH_ARGS[@]}"
  run yard scene:=yard "${LAUNCH_ARGS[@]}"
fi

if [[ $RVIZ == 1 ]]; then
  echo "demo: rviz screenshot under Xvfb"
  SCENE_ARGS=(scene:=hall)  # the hall shows the grid and the cluster boxes best
  [[ -n "$DATA" ]] && SCENE_ARGS=(data:="$DATA")
  shot() {  # rviz config, PNG name
    xvfb-run -a -s "-screen 0 1280x800x24" bash -c '
      roslaunch hfsd demo.launch rviz:=true rviz_config:="'"$1"'" monitor:=false "$@" > "'"$OUT"'/rviz.log" 2>&1 &
      L=$!
      for _ in $(seq 60); do rosnode list 2>/dev/null | grep -q /rviz && break; sleep 0.5; done
      sleep 12   # rviz window up, a few clouds drawn
      import -window root "'"$OUT/$2"'"
      kill -INT $L; wait $L || true' _ "${SCENE_ARGS[@]}"
    if [[ -s "$OUT/$2" ]]; then echo "demo: wrote $OUT/$2"; else echo "demo: no rviz screenshot (see $OUT/rviz.log)"; exit 1; fi
  }
  shot hfsd.rviz rviz.png
  shot grid.rviz rviz_grid.png   # free-space grid, cluster boxes and clustered points from above
fi

echo "demo: done; images:"
ls -1 "$OUT"/*.png | sed "s|^$ROOT/|  |"
