#!/usr/bin/env bash
# Installs the Debian packages lbmlsm needs (only the missing ones) and builds it (Release).
# Sourced by run.sh and test.sh; idempotent and quick when everything is in place.
set -euo pipefail

LBMLSM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
LBMLSM_BUILD_DIR="${LBMLSM_BUILD_DIR:-$LBMLSM_ROOT/build}"
export LBMLSM_BUILD_DIR

LBMLSM_PACKAGES=(
  g++ cmake make pkg-config
  libeigen3-dev libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler libhdf5-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-scipy python3-matplotlib python3-h5py python3-zmq python3-protobuf
)

lbmlsm_install_packages() {
  local missing=()
  for p in "${LBMLSM_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

lbmlsm_build() {
  local jobs
  jobs="$(nproc 2>/dev/null || echo 2)"
  if [ ! -f "$LBMLSM_BUILD_DIR/CMakeCache.txt" ]; then
    cmake -S "$LBMLSM_ROOT" -B "$LBMLSM_BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
  fi
  cmake --build "$LBMLSM_BUILD_DIR" -j "$jobs"
}

lbmlsm_install_packages
lbmlsm_build
