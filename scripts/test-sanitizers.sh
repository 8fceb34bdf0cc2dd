#!/usr/bin/env bash
# Builds the whole test suite with AddressSanitizer and UndefinedBehaviorSanitizer (MMC_SANITIZE: every report stops
# the test that made it) in build-sanitize/ and runs every test with ctest. Not part of scripts/test.sh: see
# docs/bad-input.md for its measured time. Usage: scripts/test-sanitizers.sh [ctest arguments...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build="${MMC_SANITIZE_BUILD_DIR:-$root/build-sanitize}"
jobs="${MMC_JOBS:-$(nproc)}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMMC_SANITIZE=ON \
  -DMMC_BUILD_BENCHMARKS=OFF
cmake --build "$build" --parallel "$jobs"
# Leaks count too; a UBSan report aborts (with its stack) instead of printing and going on.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
ctest --test-dir "$build" --output-on-failure --parallel "$jobs" --timeout 2400 "$@"
