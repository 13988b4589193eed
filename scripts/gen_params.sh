#!/usr/bin/env bash
# Rewrites the files derived from the parameter tables (cfg/HFSD.cfg, config/hfsd.yaml and
# README.md's tables between <!-- params:begin GROUP... --> and <!-- params:end -->) from the
# rows in src/core/param_table.cpp and src/ros/nodelet_params.cpp, or with --check only says
# whether they are current (exit 1 if not; test_params checks the same in ./scripts/test.sh).
# Builds hfsd_gen_params in the existing build first (./scripts/build.sh makes one).
# Usage: scripts/gen_params.sh [--check] [--build-dir DIR]
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."

MODE=--write
BUILD_DIR=build
while [[ $# -gt 0 ]]; do
  case "$1" in
    --check) MODE=--check ;;
    --build-dir) BUILD_DIR="$2"; shift ;;
    *) echo "usage: scripts/gen_params.sh [--check] [--build-dir DIR]" >&2; exit 2 ;;
  esac
  shift
done
if [[ ! -f "$BUILD_DIR/CMakeCache.txt" ]]; then
  echo "gen_params: no build in $BUILD_DIR: run ./scripts/build.sh first" >&2
  exit 1
fi
cmake --build "$BUILD_DIR" --target hfsd_gen_params -- -j2 >/dev/null
# catkin puts executables into the devel space, a plain CMake build into DIR/bin.
GEN=$(find "$(./scripts/build.sh --devel-of "$BUILD_DIR")/lib/hfsd" "$BUILD_DIR/bin" -name hfsd_gen_params -type f \
      2>/dev/null | head -n 1 || true)
if [[ -z "$GEN" ]]; then
  echo "gen_params: hfsd_gen_params not found below $BUILD_DIR" >&2
  exit 1
fi
"$GEN" "$MODE" "$PWD"
