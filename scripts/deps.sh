#!/usr/bin/env bash
# Installs the Debian packages tetragel needs, only those that are missing.
# Sourced by scripts/test.sh and scripts/quickstart.sh.
set -euo pipefail

TETRAGEL_PACKAGES=(
  build-essential cmake git pkg-config
  libeigen3-dev libhdf5-dev hdf5-tools libsqlite3-dev sqlite3 nlohmann-json3-dev
  libspdlog-dev libfmt-dev libcli11-dev libgtest-dev libbenchmark-dev
  libboost-math-dev libnlopt-dev libopenmpi-dev openmpi-bin
  json-schema-test-suite liggghts
  python3-numpy python3-matplotlib python3-h5py python3-scipy
  clang libclang-rt-14-dev
)

tetragel_install_deps() {
  local missing=()
  for p in "${TETRAGEL_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  echo "Installing missing Debian packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}
