#!/usr/bin/env bash
# The demo: simulate the default plantation, replay it with AMCL and AMCL+NDT,
# print Table III side by side and write the plots into demo-out/.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j"$(nproc)" --target agriloc

AGRILOC="$BUILD_DIR/tools/agriloc/agriloc"
OUT=${DEMO_OUT:-demo-out}
SEED=${DEMO_SEED:-1}
mkdir -p "$OUT"

echo "== 1. simulate the default plantation (seed $SEED)"
"$AGRILOC" sim --out "$OUT/sim" --seed "$SEED"

echo "== 2. replay: AMCL alone, then AMCL+NDT (start at the first reference pose, std 0.5 m / 0.25 rad)"
for mode in amcl amcl-ndt; do
  "$AGRILOC" replay --map "$OUT/sim/map.yaml" --log "$OUT/sim/run.clf" --mode "$mode" \
    --out "$OUT/$mode.tum" --stats-json "$OUT/$mode.stats.json"
done

echo "== 3. Table III (APE and RPE with delta 1 m, translation parts, as evo)"
"$AGRILOC" eval --gt "$OUT/sim/gt.tum" --est "$OUT/amcl.tum" --est2 "$OUT/amcl-ndt.tum" \
  --labels AMCL,AMCL+NDT --delta 1 --delta-unit m | tee "$OUT/table3.txt"

echo "== 4. plots (trajectory coloured by APE and RPE, as the paper's Fig. 4/5)"
for mode in amcl amcl-ndt; do
  "$AGRILOC" eval --gt "$OUT/sim/gt.tum" --est "$OUT/$mode.tum" --delta 1 --delta-unit m \
    --plot "$OUT/$mode.svg" --map "$OUT/sim/map.yaml" > /dev/null
  echo "  $OUT/$mode.svg"
done
echo "paper (Table III, Gazebo): APE RMSE AMCL 0.43 m, AMCL+NDT 0.52 m; RPE RMSE 1.46 m / 0.41 m"
