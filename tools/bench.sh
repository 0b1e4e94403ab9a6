#!/usr/bin/env bash
# make bench: every benchmark program, console table plus JSON in build/bench/.
set -euo pipefail
build=${1:-build}
mkdir -p "$build/bench"
for b in "$build"/bin/bench_*; do
  name=$(basename "$b")
  echo "== $name =="
  "$b" --benchmark_out="$build/bench/$name.json" --benchmark_out_format=json
done
echo "results: $build/bench/"
