#!/usr/bin/env bash
# Builds every libFuzzer target with clang (-DKABOUM_BUILD_FUZZERS=ON) and runs each for
# N seconds (default 60) on a seed corpus made of the project's domains.
# Usage: tests/fuzz/run_fuzz.sh [SECONDS] [BUILD_DIR]     exit 0 = no crash
set -euo pipefail
seconds="${1:-60}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${2:-$root/build-fuzz}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DKABOUM_BUILD_FUZZERS=ON \
  -DKABOUM_BUILD_TESTS=ON -DKABOUM_BUILD_BENCHMARKS=OFF \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -Wno-unknown-warning-option" >/dev/null
# (fuzzer-no-link instruments the libraries too, so libFuzzer sees their coverage)
status=0
for src in "$root"/tests/fuzz/*_fuzz.cc; do
  stem="$(basename "$src" .cc)"
  cmake --build "$build" -j2 --target "kaboum_$stem"
  corpus="$build/corpus/$stem"
  mkdir -p "$corpus"
  if [ "$stem" = planner_parser_fuzz ]; then
    # Seeds: each domain with each of its problems, NUL-separated.
    for d in "$root"/data/domains/*.kab; do
      printf '%s\0%s' "$(cat "$d")" "$(cat "$d")" > "$corpus/$(basename "$d").seed"
    done
    for pair in "force_sensing force_sensing_2" "remove_n remove_3" "bimanual_assembly bimanual_assembly_problem" \
                "stacked stacked_4" "bartender bartender_2"; do
      set -- $pair
      { cat "$root/data/domains/$1.kab"; printf '\0'; cat "$root/data/domains/$2.kab"; } > "$corpus/$1-$2.seed"
    done
  fi
  echo "== $stem: ${seconds}s"
  if ! "$build/tests/kaboum_$stem" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
       -artifact_prefix="$build/" "$corpus"; then
    status=1
  fi
done
exit $status
