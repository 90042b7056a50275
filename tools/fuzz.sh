#!/usr/bin/env bash
# Long libFuzzer runs of every fuzz target (clang, libraries instrumented; see docs/testing.md).
#
# Usage: tools/fuzz.sh [--time SECONDS] [--parallel N] [--logs DIR] [target...]
#   --time      per target (default 600)
#   --parallel  targets at once (default 2), each under nice -n 19
#   --logs      where fuzz-<target>.log and fuzz-<target>/ (grown corpus, crashes) go (default /tmp)
# Builds build-fuzz/ (AGRILOC_FUZZ=ON) first. A crash leaves its input as
# <logs>/fuzz-<target>/crash-* and the script exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."

TIME=600
PARALLEL=2
LOGS=/tmp
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) TIME=$2; shift ;;
    --parallel) PARALLEL=$2; shift ;;
    --logs) LOGS=$2; shift ;;
    -h | --help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) targets+=("$1") ;;
  esac
  shift
done

# target:corpus folder (as registered by agriloc_add_fuzzer in tests/**/CMakeLists.txt)
declare -A CORPUS=(
  [scip_parser_fuzz]=tests/drivers/scip/corpus
  [can_fuzz_candump_log]=tests/drivers/can/corpus/candump
  [can_fuzz_lynx_decoder]=tests/drivers/can/corpus/frames
  [io_fuzz_map]=tests/platform/io/corpus/map
  [io_fuzz_carmen]=tests/platform/io/corpus/carmen
  [io_fuzz_tum]=tests/platform/io/corpus/tum
  [config_fuzz]=tests/platform/config/corpus
  [runtime_state_file_fuzz]=tests/platform/runtime/corpus_state
  [dds_input_fuzz]=
  [eval_fuzz]=tests/tools/eval/corpus
  [bag_fuzz_mcap]=tests/platform/bag/corpus/mcap
  [bag_fuzz_cdr]=tests/platform/bag/corpus/cdr
)
if [ ${#targets[@]} -eq 0 ]; then targets=("${!CORPUS[@]}"); fi
for t in "${targets[@]}"; do
  [ -v "CORPUS[$t]" ] || { echo "fuzz.sh: unknown target '$t' (known: ${!CORPUS[*]})" >&2; exit 2; }
done

launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache); fi
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DAGRILOC_FUZZ=ON -DAGRILOC_BUILD_BENCHMARKS=OFF "${launcher[@]}" > /dev/null
cmake --build build-fuzz --target "${targets[@]}" -j"$(nproc)"

mkdir -p "$LOGS"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1"
run_one() {
  local t=$1 bin work
  bin=$(find build-fuzz -type f -name "$t" -perm -u+x | head -1)
  work="$LOGS/fuzz-$t"
  mkdir -p "$work/corpus"
  if [ -n "${CORPUS[$t]}" ]; then cp -r "${CORPUS[$t]}/." "$work/corpus/"; fi
  echo "fuzz.sh: $t for ${TIME} s -> $LOGS/fuzz-$t.log"
  (cd "$work" && nice -n 19 "$OLDPWD/$bin" -max_total_time="$TIME" -print_final_stats=1 corpus > "$LOGS/fuzz-$t.log" 2>&1)
}
failed=0
pids=()
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$PARALLEL" ]; do wait -n || failed=1; done
  run_one "$t" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p" || failed=1; done
for t in "${targets[@]}"; do
  stats=$(grep -E "^#[0-9]+.*(DONE|cov:)" "$LOGS/fuzz-$t.log" | tail -1 || true)
  echo "$t: ${stats:-no stats} $(ls "$LOGS/fuzz-$t"/crash-* "$LOGS/fuzz-$t"/leak-* 2>/dev/null | wc -l) findings"
done
exit $failed
