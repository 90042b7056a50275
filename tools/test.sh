#!/usr/bin/env bash
# Build agriloc and run the whole test suite (installs dependencies first).
# Usage: tools/test.sh            (build dir: build/, override with BUILD_DIR=...)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build}
WERROR=OFF
if [ "${CI:-}" = "true" ]; then WERROR=ON; fi
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DAGRILOC_WERROR=$WERROR
cmake --build "$BUILD_DIR" -j"$(nproc)"
# DDS stays on loopback, multicast off, in every test (also set per test by CTest).
export CYCLONEDDS_URI="file://$PWD/config/cyclonedds-lo.xml"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" --timeout 600
