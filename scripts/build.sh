#!/usr/bin/env bash
# Installs dependencies, then builds hfsd (Release) into build/.
# Afterwards `source build/devel/setup.bash` makes rosrun/roslaunch/rostest hfsd work.
# Usage: scripts/build.sh [--sanitize] [--build-dir DIR] [extra cmake args]
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."

BUILD_DIR=build
CMAKE_ARGS=(-DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3)
while [[ $# -gt 0 ]]; do
  case "$1" in
    --sanitize) CMAKE_ARGS+=(-DHFSD_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo); BUILD_DIR=build_sanitize ;;
    --build-dir) BUILD_DIR="$2"; shift ;;
    *) CMAKE_ARGS+=("$1") ;;
  esac
  shift
done

./scripts/install_deps.sh
JOBS=$(nproc 2>/dev/null || echo 2)
mkdir -p "$BUILD_DIR"
cmake -S . -B "$BUILD_DIR" "${CMAKE_ARGS[@]}" > "$BUILD_DIR/cmake.log" 2>&1 || { cat "$BUILD_DIR/cmake.log"; exit 1; }
cmake --build "$BUILD_DIR" -j"$JOBS"
echo "build: done in $BUILD_DIR (source $BUILD_DIR/devel/setup.bash)"
