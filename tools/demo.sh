#!/usr/bin/env bash
# The demo: simulate the default plantation, replay it with AMCL and AMCL+NDT,
# print Table III side by side and write the plots into demo-out/.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j"$(nproc)" --target agriloc
echo "demo: not wired yet"
