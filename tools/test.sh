#!/usr/bin/env bash
# Build agriloc and run the whole test suite (installs dependencies first).
#
# Usage: tools/test.sh                     plain suite (build/), then ASan + UBSan suite (build-asan/)
#        tools/test.sh --plain             the plain suite only
#        tools/test.sh --sanitize address  ASan + UBSan suite only (build-asan/)
#        tools/test.sh --sanitize thread   TSan suite only (build-tsan/)
# BUILD_DIR overrides build/ for the plain suite; JOBS the parallelism (default: nproc).
# Sanitizer details: docs/testing.md.
set -euo pipefail
cd "$(dirname "$0")/.."

suites=(plain address)
while [ $# -gt 0 ]; do
  case "$1" in
    --plain) suites=(plain) ;;
    --sanitize)
      [ $# -ge 2 ] || { echo "test.sh: --sanitize needs address or thread" >&2; exit 2; }
      case "$2" in
        address | thread) suites=("$2") ;;
        *) echo "test.sh: --sanitize $2: allowed values are address, thread" >&2; exit 2 ;;
      esac
      shift ;;
    -h | --help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done

tools/install-deps.sh
JOBS=${JOBS:-$(nproc)}
WERROR=OFF
if [ "${CI:-}" = "true" ]; then WERROR=ON; fi
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache); fi
# DDS stays on loopback, multicast off, in every test (also set per test by CTest).
export CYCLONEDDS_URI="file://$PWD/config/cyclonedds-lo.xml"

run_suite() {
  local suite=$1 dir args=() ctest_args=()
  case "$suite" in
    plain)
      dir=${BUILD_DIR:-build}
      args=(-DCMAKE_BUILD_TYPE=Release -DAGRILOC_WERROR=$WERROR -DAGRILOC_SANITIZE=) ;;
    address)
      dir=build-asan
      # Warnings are the plain build's job: sanitizer instrumentation changes GCC's flow analysis.
      args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGRILOC_SANITIZE=address -DAGRILOC_BUILD_BENCHMARKS=OFF) ;;
    thread)
      dir=build-tsan
      args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGRILOC_SANITIZE=thread -DAGRILOC_BUILD_BENCHMARKS=OFF) ;;
  esac
  local t0=$SECONDS
  echo "=== test.sh: $suite suite in $dir/"
  cmake -S . -B "$dir" "${args[@]}" "${launcher[@]}"
  cmake --build "$dir" -j"$JOBS"
  (
    # Any report fails the test that caused it.
    export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=4:suppressions=$PWD/tests/tsan.supp"
    ctest --test-dir "$dir" --output-on-failure -j"$JOBS" --timeout 1800 "${ctest_args[@]}"
  )
  echo "=== test.sh: $suite suite passed in $((SECONDS - t0)) s"
}

for s in "${suites[@]}"; do run_suite "$s"; done
