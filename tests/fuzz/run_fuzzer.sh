#!/bin/sh
# Runs one mmc fuzzer for a bounded time: run_fuzzer.sh FUZZER SECONDS CORPUS DICT|- SEED...
# CORPUS (created if missing) is seeded with every SEED file (a folder: its files; a missing path is skipped with a
# note), then FUZZER runs for SECONDS on it. A crash, sanitizer report, leak, hang (10 s per input) or out-of-memory
# (one allocation over 1 GiB, or 2 GiB in all) fails the run and leaves the input in CORPUS/../artifacts/.
set -eu
fuzzer=$1 seconds=$2 corpus=$3 dict=$4
shift 4
mkdir -p "$corpus" "$corpus/../artifacts"
add_seed() {
  # content-addressed names: re-seeding the same file does not grow the corpus
  name=$(cksum < "$1" | cut -d' ' -f1)
  cp "$1" "$corpus/seed-$name"
}
for seed in "$@"; do
  if [ -d "$seed" ]; then
    for f in "$seed"/*; do [ -f "$f" ] && add_seed "$f"; done
  elif [ -f "$seed" ]; then
    add_seed "$seed"
  else
    echo "run_fuzzer: no seed $seed (skipped)"
  fi
done
set -- -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -print_final_stats=1 \
  -artifact_prefix="$corpus/../artifacts/$(basename "$fuzzer")-"
[ "$dict" != "-" ] && set -- "$@" -dict="$dict"
exec "$fuzzer" "$@" "$corpus"
