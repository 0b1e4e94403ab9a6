#!/usr/bin/env bash
# make fuzz: builds the libFuzzer targets (preset fuzz: clang, ASan + UBSan) and runs each for
# FUZZ_SECONDS (default 60) from its seed corpus in tests/fuzz/corpus/<target>. New inputs
# stay in build-fuzz/corpus/<target> (never in the repository); a crash is written to
# build-fuzz/crashes/<target>-* and fails the run: fix it, then keep the input in
# tests/fuzz/regressions/<target>/ (every build replays those as tests).
set -euo pipefail
seconds=${FUZZ_SECONDS:-60}
jobs=${JOBS:-$(nproc)}
cmake --preset fuzz > /dev/null
cmake --build --preset fuzz -j "$jobs" --target fuzz_pack fuzz_scene fuzz_obj fuzz_image
status=0
for t in pack scene obj image; do
  work=build-fuzz/corpus/$t
  mkdir -p "$work" build-fuzz/crashes
  echo "== fuzz_$t for ${seconds} s (seeds: tests/fuzz/corpus/$t)"
  if ! build-fuzz/bin/fuzz_$t "$work" "tests/fuzz/corpus/$t" -max_total_time="$seconds" -timeout=10 \
       -rss_limit_mb=2048 -max_len=262144 -print_final_stats=1 -artifact_prefix="build-fuzz/crashes/$t-" \
       > "build-fuzz/fuzz_$t.log" 2>&1; then
    echo "fuzz_$t FAILED: see build-fuzz/fuzz_$t.log and build-fuzz/crashes/"
    tail -40 "build-fuzz/fuzz_$t.log"
    status=1
  else
    grep -E "stat::number_of_executed_units|stat::new_units_added" "build-fuzz/fuzz_$t.log" | tr '\n' ' '
    echo
  fi
done
exit $status
