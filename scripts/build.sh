#!/usr/bin/env bash
# Installs dependencies, then builds hfsd (Release) into build/, its devel space into devel/
# (the layout of a catkin workspace: rosrun skips everything below the package's own build/,
# so the executables must not live there). Afterwards `source devel/setup.bash` makes
# rosrun/roslaunch/rostest hfsd work.
# --sanitize builds into build/sanitize/ (devel space build/sanitize/devel: below build/, so
# rosrun never finds two of each executable); --build-dir DIR puts the devel space in DIR/devel.
# Usage: scripts/build.sh [--sanitize] [--build-dir DIR] [extra cmake args]
#        scripts/build.sh --devel-of DIR   prints the devel space of the build in DIR
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."

# The devel space of a build directory: devel/ for build/, DIR/devel for any other.
devel_of() {
  if [[ "${1%/}" == build ]]; then echo "$PWD/devel"; else echo "$PWD/${1%/}/devel"; fi
}
if [[ "${1:-}" == --devel-of ]]; then devel_of "$2"; exit 0; fi

BUILD_DIR=build
CMAKE_ARGS=(-DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3)
while [[ $# -gt 0 ]]; do
  case "$1" in
    --sanitize) CMAKE_ARGS+=(-DHFSD_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo); BUILD_DIR=build/sanitize ;;
    --build-dir) BUILD_DIR="$2"; shift ;;
    *) CMAKE_ARGS+=("$1") ;;
  esac
  shift
done

./scripts/install_deps.sh
JOBS=$(nproc 2>/dev/null || echo 2)
mkdir -p "$BUILD_DIR"
DEVEL=$(devel_of "$BUILD_DIR")
cmake -S . -B "$BUILD_DIR" "${CMAKE_ARGS[@]}" -DCATKIN_DEVEL_PREFIX="$DEVEL" > "$BUILD_DIR/cmake.log" 2>&1 ||
  { cat "$BUILD_DIR/cmake.log"; exit 1; }
# A devel space left in build/ by an older layout would hold stale executables.
if [[ "$DEVEL" != "$PWD/$BUILD_DIR/devel" && -d "$BUILD_DIR/devel" ]]; then
  echo "build: removing the old devel space $BUILD_DIR/devel (now $DEVEL)"
  rm -rf "$BUILD_DIR/devel"
fi
cmake --build "$BUILD_DIR" -j"$JOBS"
echo "build: done in $BUILD_DIR (source ${DEVEL#"$PWD/"}/setup.bash)"
