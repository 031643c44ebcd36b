#!/usr/bin/env bash
# README command 2: install what is missing, build (Release, warnings as errors), run the tests.
# Usage: scripts/test.sh [extra ctest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
tetragel_install_deps

jobs=$(nproc)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTETRAGEL_WERROR=ON
cmake --build build -j"$jobs"
cd build
ctest --output-on-failure -j"$jobs" "$@"
