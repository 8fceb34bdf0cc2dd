#!/usr/bin/env bash
# Sets up a Debian 12 machine, builds everything and runs the whole test suite (the README's test command), then
# builds the readers' fuzzers with clang and runs each for a few seconds (scripts/fuzz.sh; MMC_SKIP_FUZZ=1 skips it).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh"
build="${MMC_BUILD_DIR:-$root/build}"
ctest --test-dir "$build" --output-on-failure --parallel "$(nproc)" --timeout 900
if [ "${MMC_SKIP_FUZZ:-0}" != "1" ]; then
  bash "$root/scripts/fuzz.sh" "${MMC_FUZZ_SECONDS:-5}"
fi
