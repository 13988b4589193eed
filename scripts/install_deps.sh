#!/usr/bin/env bash
# Installs every Debian package hfsd needs. Idempotent: when everything is present it only
# checks (about a second); `apt-get update` runs only when something is missing.
# Usage: scripts/install_deps.sh [--rviz] [--fuzz] [--fuzz-coverage]
#   --rviz adds rviz, Xvfb and ImageMagick; --fuzz adds clang 14 and its libFuzzer/sanitizer
#   runtimes (scripts/fuzz.sh); --fuzz-coverage also llvm-14 (llvm-cov, fuzz.sh --coverage)
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH

PKGS=(
  build-essential cmake
  ros-base-dev catkin python3-catkin-pkg rosbash python3-rostest python3-roslaunch python3-rosbag
  libnodeletlib-dev libnodeletlib-tools libnodelet-topic-tools-dev
  libpcl-ros-dev libpcl-conversions-dev libpcl-msgs-dev libpcl-dev
  libtf2-sensor-msgs-dev libtf2-eigen-dev tf2-tools
  libcv-bridge-dev libopencv-dev libeigen3-dev
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  libdiagnostic-updater-dev python3-sensor-msgs libnav-msgs-dev libvisualization-msgs-dev
  python3-nav-msgs python3-pcl-msgs python3-visualization-msgs python3-diagnostic-msgs python3-rostopic
  libgtest-dev libgmock-dev python3-nose libbenchmark-dev
  catkin-lint
  pybind11-dev python3-pybind11 python3-dev python3-numpy python3-pytest python3-matplotlib
  clang-format-14
)
for opt in "$@"; do
  case "$opt" in
    --rviz) PKGS+=(rviz xvfb xauth imagemagick) ;;
    --fuzz) PKGS+=(clang-14 libclang-rt-14-dev) ;;
    --fuzz-coverage) PKGS+=(clang-14 libclang-rt-14-dev llvm-14) ;;
    *) echo "install_deps: unknown option '$opt'" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install_deps: all ${#PKGS[@]} packages present"
  exit 0
fi
echo "install_deps: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install_deps: done"
