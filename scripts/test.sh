#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (packages), builds inkpass and runs the test suite.
#   scripts/test.sh          release build (build/release) + ctest
#   scripts/test.sh --asan   ASan+UBSan build (build/asan) + ctest
set -euo pipefail
cd "$(dirname "$0")/.."

preset=release
if [ "${1:-}" = "--asan" ]; then preset=asan; fi

scripts/install-deps.sh
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$(nproc)"
ctest --preset "$preset" -j "$(nproc)"
