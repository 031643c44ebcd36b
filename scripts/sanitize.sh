#!/usr/bin/env bash
# ASan+UBSan build of everything, then the unit-test tier (label "unit").
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
tetragel_install_deps
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTETRAGEL_SANITIZE=ON -DTETRAGEL_WERROR=ON
cmake --build build-asan -j"$(nproc)"
cd build-asan
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --output-on-failure -L unit -j"$(nproc)" "$@"
