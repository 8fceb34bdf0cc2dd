#!/usr/bin/env bash
# Builds the readers' libFuzzer targets (tests/fuzz, clang-14) in build-fuzz/ and runs each for SECONDS (default 5)
# on its corpus through ctest (label fuzz). CI runs it after the tests (scripts/test.sh); a longer run:
# scripts/fuzz.sh 600. Findings are left in build-fuzz/tests/fuzz/corpus/artifacts/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build="${MMC_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds="${1:-5}"
cc="${MMC_FUZZ_CC:-clang-14}" cxx="${MMC_FUZZ_CXX:-clang++-14}"
command -v "$cxx" >/dev/null || { echo "fuzz: $cxx not found (scripts/setup.sh installs clang-14 libclang-rt-14-dev)"; exit 1; }
# Only the readers' targets: no tests, tools or benchmarks in this build.
CC="$cc" CXX="$cxx" cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMMC_BUILD_FUZZERS=ON \
  -DMMC_FUZZ_SECONDS="$seconds" -DMMC_BUILD_TESTS=OFF -DMMC_BUILD_TOOLS=OFF -DMMC_BUILD_BENCHMARKS=OFF -DMMC_INSTALL=OFF
cmake --build "$build" --parallel "$(nproc)"
ctest --test-dir "$build" --output-on-failure --parallel "$(nproc)" -L fuzz
