#!/bin/sh
# The covariance coverage table of docs/integrity.md: simulated worlds (ideal
# and realistic, several seeds, injected faults) and MIT CSAIL, each replayed
# with the shipped configuration and scored by `agriloc bench-coverage`.
# usage: tools/coverage.sh [BUILD_DIR] [WORK_DIR]   (default build, /tmp/agriloc-coverage)
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
WORK=${2:-/tmp/agriloc-coverage}
A=$BUILD/tools/agriloc/agriloc
CFG=$ROOT/config/agriloc.yaml
MIT=${AGRILOC_SHARED_DIR:-$ROOT/../shared}/data/mit-csail
[ -d "$MIT" ] || MIT=/work/shared/data/mit-csail
mkdir -p "$WORK"
run() {  # name, sim options...
  name=$1; shift
  "$A" sim --out "$WORK/$name" --minutes 2 "$@" >/dev/null
  "$A" replay --map "$WORK/$name/map.yaml" --log "$WORK/$name/run.clf" --out "$WORK/$name/est.tum" \
    --cov-out "$WORK/$name/est.cov" --config "$CFG" --quiet 2>/dev/null
  "$A" bench-coverage --gt "$WORK/$name/gt.tum" --cov "$WORK/$name/est.cov" --label "$name" --markdown | tail -n 1
}
echo "| run | scans | NEES | in 95 % | in 99 % | yaw in 95 % | median std [m] | RMSE [m] | max err [m] | calibrated |"
echo "|---|---|---|---|---|---|---|---|---|---|"
run ideal-1 --seed 1
run ideal-2 --seed 2
run ideal-3 --seed 3
run realistic-1 --seed 1 --world realistic
run realistic-2 --seed 2 --world realistic
run realistic-3 --seed 3 --world realistic
run aliased-rows-6 --seed 6 --grid perfect
run odom-fault-4 --seed 4 --world realistic --odom-fault 40
run kidnap-5 --seed 5 --kidnap 50
if [ -f "$MIT/mit-csail.clf" ]; then
  "$A" replay --map "$MIT/mit-csail_map.yaml" --log "$MIT/mit-csail.clf" --start-at-gt "$MIT/mit-csail.gt.tum" \
    --out "$WORK/mit.tum" --cov-out "$WORK/mit.cov" --config "$ROOT/tests/tools/agriloc/mit-csail.yaml" --quiet 2>/dev/null
  "$A" bench-coverage --gt "$MIT/mit-csail.gt.tum" --cov "$WORK/mit.cov" --label "mit-csail" --markdown | tail -n 1
  "$A" bench-coverage --gt "$MIT/mit-csail.gt.tum" --cov "$WORK/mit.cov" --ref-std 0.025 \
    --label "mit-csail, reference 2.5 cm" --markdown | tail -n 1
fi
