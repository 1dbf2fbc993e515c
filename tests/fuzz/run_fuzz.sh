#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ with clang (libFuzzer + AddressSanitizer +
# UndefinedBehaviorSanitizer, every UB report fatal) into their own build folder and runs
# each for SECONDS seconds on its seed corpus (tests/fuzz/corpus/<target>/, copied into the
# build folder so the repository's seeds are never modified). Prints one line per target
# with its executions per second; a crash, sanitizer report, leak, timeout or out-of-memory
# leaves the input in BUILD_DIR/artifacts/ and makes the script exit 1.
# Usage: tests/fuzz/run_fuzz.sh [SECONDS [BUILD_DIR [TARGET...]]]
#   SECONDS    per target (default 60)       BUILD_DIR  default <repo>/build-fuzz
#   TARGET     e.g. kab_parser_fuzz (default: every tests/fuzz/*_fuzz.cc)
# KABOUM_FUZZ_SKIP_BUILD=1 runs the targets already built in BUILD_DIR (e.g. several
# invocations with different TARGETs at once); KABOUM_FUZZ_BUILD_JOBS: build parallelism (2).
# Needs clang and libclang-rt-<version>-dev (Debian 12: clang-14, libclang-rt-14-dev).
# (The body is one function, parsed whole before it runs, so editing this file does not
# disturb a run in progress.)
set -euo pipefail
main() {
seconds="${1:-60}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${2:-$root/build-fuzz}"
shift $(( $# > 2 ? 2 : $# ))
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for src in "$root"/tests/fuzz/*_fuzz.cc; do targets+=("$(basename "$src" .cc)"); done
fi
case "$seconds" in ''|*[!0-9]*) echo "run_fuzz.sh: SECONDS '$seconds' is not a whole number" >&2; exit 2;; esac
command -v clang++ >/dev/null || { echo "run_fuzz.sh: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }

start=$(date +%s)
mkdir -p "$build"
if [ "${KABOUM_FUZZ_SKIP_BUILD:-0}" != 1 ]; then
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DKABOUM_BUILD_FUZZERS=ON \
  -DKABOUM_BUILD_TESTS=ON -DKABOUM_BUILD_BENCHMARKS=OFF -DKABOUM_WERROR=OFF \
  -DCMAKE_C_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all" \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -Wno-unknown-warning-option" \
  >"$build/configure.log" 2>&1 || { cat "$build/configure.log" >&2; exit 2; }
# (fuzzer-no-link instruments the libraries too, so libFuzzer sees their coverage; only the
# targets and the libraries they link are built)
cmake --build "$build" -j"${KABOUM_FUZZ_BUILD_JOBS:-2}" --target "${targets[@]/#/kaboum_}"
echo "== fuzz build: $(( $(date +%s) - start )) s"
fi

seeds() {  # target corpus-dir: the repository's seeds (+ the project's domains and scenes)
  local target="$1" dir="$2" d p
  if [ -d "$root/tests/fuzz/corpus/$target" ]; then cp -f "$root/tests/fuzz/corpus/$target"/* "$dir"/; fi
  if [ "$target" = kab_parser_fuzz ]; then
    # Each domain of data/domains with one of its problems, NUL-separated.
    for pair in force_sensing:force_sensing_2 remove_n:remove_3 stacked:stacked_4 \
                bimanual_assembly:bimanual_assembly_problem bartender:bartender_2; do
      d="$root/data/domains/${pair%%:*}.kab" p="$root/data/domains/${pair##*:}.kab"
      { cat "$d"; printf '\0'; cat "$p"; } > "$dir/${pair/:/-}.seed"
    done
  fi
  if [ "$target" = scene_json_fuzz ]; then cp -f "$root"/data/demo/*.scene.json "$dir"/; fi
  if [ "$target" = tamp_scene_fuzz ]; then
    for d in "$root"/scenarios/*/scene.json; do cp -f "$d" "$dir/$(basename "$(dirname "$d")").json"; done
  fi
}

status=0
mkdir -p "$build/artifacts" "$build/fuzz-logs"
printf '%-22s %10s %12s %8s  %s\n' target seconds executions exec/s result
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  mkdir -p "$corpus"
  seeds "$t" "$corpus"
  dict=()
  [ -f "$root/tests/fuzz/$t.dict" ] && dict=(-dict="$root/tests/fuzz/$t.dict")
  log="$build/fuzz-logs/$t.log"
  result=ok
  if ! "$build/tests/kaboum_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
       -max_len=65536 -print_final_stats=1 -artifact_prefix="$build/artifacts/$t-" \
       "${dict[@]}" "$corpus" >"$log" 2>&1; then
    result="FAILED (see $log)"
    status=1
  fi
  if grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer)|runtime error:' "$log"; then
    result="FAILED: sanitizer report (see $log)"
    status=1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  printf '%-22s %10s %12s %8s  %s\n' "$t" "$seconds" "${runs:-?}" "${rate:-?}" "$result"
  [ "$result" = ok ] || tail -40 "$log" >&2
done
echo "== fuzzing done in $(( $(date +%s) - start )) s"
return $status
}
main "$@"
exit $?
